/**
 * One run's page (#/runs/<id>): what it was, how it went, its downloads (transitions, MCAP, dataset), its
 * video beside its H trace, and what produced it (its rig, the settings in force and the code). Any rig's
 * run is shown; only its own server drives it.
 */
import { urls } from "../api";
import type { AppContext, View } from "../context";
import { h } from "../dom";
import { date, num, params, revolutions } from "../format";
import type { Run } from "../types";
import { datasetDownload } from "./dataset-download";
import { provenancePanel } from "./provenance";
import { runVideoPanel } from "./run-video";

function fact(label: string, value: Node | string, testid?: string): HTMLElement[] {
  return [h("dt", {}, label), h("dd", { testid }, value)];
}

/** Delete the run (operator only; a running run cannot be), after the operator confirms it. */
function deleteButton(ctx: AppContext, run: Run): HTMLElement {
  const button = h(
    "button",
    {
      testid: "run-delete",
      "data-operator": true,
      title: "delete the run with its transitions and frames; models fitted on it stay",
    },
    "Delete",
  ) as HTMLButtonElement;
  button.disabled = run.status === "running";
  button.addEventListener("click", async () => {
    if (!window.confirm(`Delete run ${run.id} with its transitions and frames?`)) return;
    button.disabled = true;
    const deleted = await ctx.errors.guard(`Delete run ${run.id}`, async () => {
      await ctx.api.deleteRun(run.id);
      return true;
    });
    if (deleted) window.location.hash = "#/data";
    else button.disabled = false;
  });
  return button;
}

function runPage(
  run: Run,
  ownRig: string | undefined,
  download: HTMLElement,
  remove: HTMLElement,
  video: HTMLElement,
): HTMLElement {
  const own = run.rig === ownRig;
  const evaluation = run.kind === "evaluation";
  return h(
    "div",
    { testid: "run-page", "data-run-id": run.id },
    h(
      "section",
      { class: "panel" },
      h(
        "div",
        { class: "panel-head" },
        h("h2", {}, `Run ${run.id}: ${run.kind}`),
        h(
          "div",
          { class: "row" },
          h(
            "a",
            { href: urls.transitionsCsv(run.id), download: `run-${run.id}-transitions.csv` },
            "transitions CSV",
          ),
          h(
            "a",
            {
              href: urls.mcap(run.id),
              download: `run_${run.id}.mcap`,
              testid: "download-mcap",
              title: "the run for Foxglove: camera, detections, H, H̄, actions, servo targets, provenance",
            },
            "MCAP (Foxglove)",
          ),
          download,
          remove,
        ),
      ),
      h(
        "dl",
        { class: "facts" },
        ...fact("rig", h("span", { class: own ? "rig own" : "rig" }, run.rig), "run-rig"),
        ...fact("status", h("span", { class: `status ${run.status}` }, run.status), "run-status"),
        ...fact("reason", run.reason ?? "—"),
        ...fact(
          run.kind === "exploration" ? "schedule" : "policy",
          run.kind === "exploration"
            ? `${run.schedule ?? ""} ${params(run.params)}`
            : run.policy_id === null
              ? "—"
              : h("span", {}, `${run.policy_id}: ${String(run.params.policy ?? "")}`),
        ),
        ...fact("revolutions", revolutions(run.revolutions_done, run.revolutions_planned), "run-revolutions"),
        ...fact("settle holds", String(run.settle_h_bars?.length ?? 0)),
        ...fact("started", date(run.started_at)),
        ...fact("ended", date(run.ended_at)),
        ...(evaluation
          ? [
              ...fact("α", num(run.alpha)),
              ...fact("H̄", num(run.h_bar)),
              ...fact("C̄", num(run.c_bar)),
              ...fact("R̄", num(run.r_bar)),
            ]
          : []),
      ),
      own
        ? null
        : h(
            "p",
            { class: "muted small", testid: "run-other-rig" },
            `Recorded by rig ${run.rig}: this server drives ${ownRig ?? "another rig"}, so it shows this run ` +
              "but cannot control that rig.",
          ),
    ),
    video,
    provenancePanel("run", run.provenance),
  );
}

export const runView: View = (root, ctx, args) => {
  const id = Number(args[0]);
  root.append(h("p", {}, h("a", { href: "#/data" }, "← all runs")));
  if (!Number.isInteger(id) || id < 1) {
    root.append(h("p", { class: "muted" }, "no such run"));
    return () => undefined;
  }
  let stopVideo: () => void = () => undefined;
  let left = false;
  void (async () => {
    const [run, rig] = await Promise.all([
      ctx.errors.guard(`Load run ${id}`, () => ctx.api.run(id)),
      ctx.rig.current ?? ctx.api.rig().catch(() => null),
    ]);
    if (!run || left) return;
    const video = runVideoPanel(ctx, run);
    stopVideo = video.stop;
    root.append(
      runPage(
        run,
        rig?.rig_name,
        datasetDownload(ctx, () => [run.id]),
        deleteButton(ctx, run),
        video.element,
      ),
    );
  })();
  return () => {
    left = true;
    stopVideo();
  };
};
