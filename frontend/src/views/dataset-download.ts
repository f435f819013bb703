/**
 * The "Download dataset" button: the chosen runs as a dataset (GET /api/datasets, a zip of Parquet tables
 * and a manifest that `gyre import` loads into any Gyre database). Fetched with the session cookie, so a
 * refusal shows in the error banner rather than as a saved error page.
 */
import { ApiError, detailText, unanswered, urls } from "../api";
import type { AppContext } from "../context";
import { h } from "../dom";
import { downloadBlob } from "../download";

const FILENAME = /filename="([^"]+)"/;

async function fetchDataset(ids: number[], signal?: AbortSignal): Promise<{ name: string; blob: Blob }> {
  let response: Response;
  try {
    response = await fetch(urls.dataset(ids), { credentials: "same-origin", signal });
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
 * A button that downloads the runs `runIds` gives when clicked; with `watch`, it is enabled only while
 * some are chosen, re-checked whenever `watch` (the runs table) is redrawn or a checkbox in it changes.
 */
export function datasetDownload(
  ctx: AppContext,
  runIds: () => number[],
  watch?: HTMLElement,
): HTMLButtonElement {
  const button = h("button", { testid: "download-dataset", title: "Parquet tables and a manifest, zipped" });
  const update = () => {
    const ids = runIds();
    button.disabled = ids.length === 0;
    const runs = ids.length === 1 ? "1 run" : `${ids.length} runs`;
    button.textContent = ids.length ? `Download dataset (${runs})` : "Download dataset";
  };
  button.addEventListener("click", async () => {
    const ids = runIds();
    button.disabled = true;
    button.textContent = "preparing the dataset…";
    const dataset = await ctx.errors.guard("Download dataset", () => fetchDataset(ids, ctx.api.signal));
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
