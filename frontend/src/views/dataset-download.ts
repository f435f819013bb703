/**
 * The "Download dataset" and "Download LeRobot" buttons: the chosen runs as a zip from GET /api/datasets,
 * either Parquet tables and a manifest that `gyre import` loads into any Gyre database, or LeRobot's layout
 * (docs/lerobot.md). Fetched with the session cookie, so a refusal (a run LeRobot cannot hold: without its
 * whole video) shows in the error banner rather than as a saved error page.
 */
import { ApiError, detailText, unanswered, urls } from "../api";
import type { AppContext } from "../context";
import { h } from "../dom";
import { downloadBlob } from "../download";
import type { DatasetLayout } from "../types";

const BUTTONS: Record<DatasetLayout, { label: string; title: string }> = {
  gyre: { label: "Download dataset", title: "Parquet tables and a manifest, zipped" },
  lerobot: {
    label: "Download LeRobot",
    title: "LeRobot's v3.0 layout, zipped: each run an episode with its video",
  },
};

const FILENAME = /filename="([^"]+)"/;

async function fetchDataset(
  ids: number[],
  layout: DatasetLayout,
  signal?: AbortSignal,
): Promise<{ name: string; blob: Blob }> {
  let response: Response;
  try {
    response = await fetch(urls.dataset(ids, layout), { credentials: "same-origin", signal });
  } catch (err) {
    throw unanswered("GET /api/datasets", err, signal);
  }
  if (!response.ok) {
    const payload = (await response.json().catch(() => ({}))) as { detail?: unknown };
    const message = payload.detail !== undefined ? detailText(payload.detail) : response.statusText;
    throw new ApiError(response.status, message);
  }
  const disposition = response.headers.get("Content-Disposition") ?? "";
  const name = FILENAME.exec(disposition)?.[1] ?? `runs_${ids.join("_")}.zip`;
  try {
    return { name, blob: await response.blob() };
  } catch (err) {
    throw unanswered("GET /api/datasets", err, signal);
  }
}

/**
 * A button that downloads the runs `runIds` gives, laid out as `layout`, when clicked; with `watch`, it is
 * enabled only while some are chosen, re-checked whenever `watch` (the runs table) is redrawn or a checkbox
 * in it changes.
 */
export function datasetDownload(
  ctx: AppContext,
  runIds: () => number[],
  watch?: HTMLElement,
  layout: DatasetLayout = "gyre",
): HTMLButtonElement {
  const { label, title } = BUTTONS[layout];
  const testid = layout === "gyre" ? "download-dataset" : `download-${layout}`;
  const button = h("button", { testid, title });
  const update = () => {
    const ids = runIds();
    button.disabled = ids.length === 0;
    const runs = ids.length === 1 ? "1 run" : `${ids.length} runs`;
    button.textContent = ids.length ? `${label} (${runs})` : label;
  };
  button.addEventListener("click", async () => {
    const ids = runIds();
    button.disabled = true;
    button.textContent = "preparing the dataset…";
    const dataset = await ctx.errors.guard(label, () => fetchDataset(ids, layout, ctx.api.signal));
    if (dataset) downloadBlob(dataset.name, dataset.blob);
    update();
  });
  if (watch) {
    watch.addEventListener("change", update);
    new MutationObserver(update).observe(watch, { childList: true, subtree: true });
  }
  update();
  return button;
}
