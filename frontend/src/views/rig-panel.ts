/** The rig status panel: current run with its progress, loop statistics, faults and the last detection. */
import { h, replace } from "../dom";
import { num, params } from "../format";
import { ProgressBar } from "../progress";
import type { Rig, Run } from "../types";

export interface RigPanel {
  element: HTMLElement;
  update: (rig: Rig) => void;
  updateRun: (run: Run) => void;
}

export function rigPanel(): RigPanel {
  const progress = new ProgressBar("progress-bar");
  const runLine = h("div", { class: "run-line", testid: "current-run" }, "no run");
  const stats = h("div", { testid: "loop-stats" });
  const faults = h("ul", { class: "faults", testid: "faults" });
  const detection = h("div", { class: "muted", testid: "detection" });

  let lastRun: Run | null = null;
  const showRun = (run: Run | null, current: boolean) => {
    if (!run) {
      runLine.textContent = "no run yet";
      delete runLine.dataset.runId;
      delete runLine.dataset.status;
      progress.clear();
      return;
    }
    const schedule = run.schedule ? ` (${run.schedule})` : "";
    const what = `${current ? "run" : "last run"} ${run.id} · ${run.kind}${schedule}`;
    const why = run.reason ? ` (${run.reason})` : "";
    runLine.textContent = `${what} · ${run.status}${why} · ${params(run.params)}`;
    runLine.dataset.runId = String(run.id);
    runLine.dataset.status = run.status;
    progress.set(run.revolutions_done, run.revolutions_planned, run.status);
  };

  /** A run update from the live stream: kept so the run that just ended stays on show. */
  const updateRun = (run: Run) => {
    const stale =
      lastRun !== null &&
      (run.id < lastRun.id || (run.id === lastRun.id && run.revolutions_done < lastRun.revolutions_done));
    if (stale) return;
    lastRun = run;
    showRun(run, run.status === "running");
  };

  const update = (rig: Rig) => {
    if (rig.run) updateRun(rig.run);
    else showRun(lastRun, false);
    const s = rig.stats;
    const sections = Object.entries(s.section_p99_ms ?? {}).map(([name, ms]) => `${name} ${num(ms)}`);
    replace(
      stats,
      h(
        "dl",
        { class: "facts narrow" },
        ...fact("ticks", String(s.ticks)),
        ...fact("overruns", String(s.overruns)),
        ...fact("detect fails", String(s.detection_failures)),
        ...fact("clamped", String(s.clamped_targets)),
        ...fact("tick p50/p99", `${num(s.tick_p50_ms, 1)}/${num(s.tick_p99_ms, 1)} ms`),
        ...fact("lateness", `${num(s.lateness_ms, 1)} ms`),
        ...fact("recorder backlog", String(s.recorder_backlog ?? "—")),
        ...fact("recorder failures", String(s.recorder_failures ?? "—")),
      ),
      h("div", { class: "muted small" }, `section p99 (ms): ${sections.join(" · ")}`),
      h(
        "div",
        { class: "muted small" },
        `rig: ${rig.rig} · sim speed ${rig.sim_speed}× · loop ${s.scheduling}` +
          (s.servo_verified ? "" : " · servo unverified (the controller never answers)"),
      ),
    );
    const reason = rig.estop_reason && !rig.faults.includes(rig.estop_reason) ? [rig.estop_reason] : [];
    const lines = [...reason, ...rig.faults];
    replace(
      faults,
      ...(lines.length ? lines.map((line) => h("li", {}, line)) : [h("li", { class: "ok" }, "no faults")]),
    );
    const d = rig.last_detection;
    detection.textContent = d
      ? d.ok
        ? `H = ${num(d.h)} px · ball ${pixel(d.ball)} · patch ${pixel(d.patch)}`
        : `detection failed: ${d.reason ?? "unknown"}`
      : "no detection yet";
  };

  const element = h(
    "section",
    { class: "panel" },
    h("h2", {}, "Run"),
    runLine,
    progress.element,
    h("h3", {}, "Loop"),
    stats,
    h("h3", {}, "Faults"),
    faults,
    h("h3", {}, "Detection"),
    detection,
  );
  return { element, update, updateRun };
}

function fact(label: string, value: string): HTMLElement[] {
  return [h("dt", {}, label), h("dd", {}, value)];
}

function pixel(point: number[] | null): string {
  return point ? point.map((v) => v.toFixed(0)).join(", ") : "—";
}
