/**
 * Live view: camera, streaming H / H̄ / control trace (Figure 4), the run's progress, and the rig's buttons
 * (e-stop is in the header, on every view).
 */
import { LiveTraceChart } from "../charts/live-trace";
import type { AppContext, View } from "../context";
import { downloadText } from "../download";
import { field, h, numberInput } from "../dom";
import { traceCsv } from "../trace-buffer";
import type { ExplorationRequest, Rig } from "../types";
import { cameraPanel } from "./camera";
import { explorationForm } from "./exploration-form";
import { rigPanel } from "./rig-panel";

const REDRAW_MS = 100;

export const liveView: View = (root, ctx) => {
  const buffer = ctx.trace;
  const camera = cameraPanel();
  const status = rigPanel();
  const exploration = explorationForm();

  const windowInput = numberInput("window_s", buffer.windowSeconds, { min: 1, max: 3600 });
  const pauseButton = h("button", { testid: "pause" }, "Pause");
  const csvButton = h("button", { testid: "download-csv" }, "Download CSV");
  const traceInfo = h("span", { class: "muted", testid: "trace-info" }, "0 frames");
  const traceBox = h("div", { class: "chart", testid: "live-trace", "data-points": 0 });

  const buttons = controlButtons(ctx, exploration.request);

  root.append(
    h(
      "div",
      { class: "live-grid" },
      h(
        "div",
        { class: "live-main" },
        h("section", { class: "panel" }, h("h2", {}, "Control"), exploration.element, buttons.element),
        h(
          "section",
          { class: "panel" },
          h(
            "div",
            { class: "panel-head" },
            h("h2", {}, "H per frame, H̄ per revolution, control signal"),
            h("div", { class: "row" }, field("window (s)", windowInput), pauseButton, csvButton, traceInfo),
          ),
          traceBox,
        ),
      ),
      h(
        "div",
        { class: "live-side" },
        h("section", { class: "panel" }, h("h2", {}, "Camera"), camera.element),
        status.element,
      ),
    ),
  );

  const chart = new LiveTraceChart(traceBox);
  let paused = false;
  let shownVersion = -1;
  let shown = buffer.snapshot();

  const redraw = () => {
    if (paused || shownVersion === buffer.version) return;
    shownVersion = buffer.version;
    shown = buffer.snapshot();
    chart.update(shown, buffer.windowSeconds);
    traceBox.dataset.points = String(shown.t_s.length);
    traceBox.dataset.tEnd = shown.t_s.length ? String(shown.t_s[shown.t_s.length - 1]) : "";
    traceBox.dataset.revolutions = String(shown.h_bar.filter((v) => v !== null).length);
    traceInfo.textContent = `${shown.t_s.length} frames in window`;
  };
  const redrawTimer = window.setInterval(redraw, REDRAW_MS);

  windowInput.addEventListener("change", () => {
    if (windowInput.valueAsNumber > 0) buffer.setWindow(windowInput.valueAsNumber);
    redraw();
  });
  pauseButton.addEventListener("click", () => {
    paused = !paused;
    pauseButton.textContent = paused ? "Resume" : "Pause";
    pauseButton.classList.toggle("active", paused);
    traceBox.dataset.paused = String(paused);
    redraw();
  });
  csvButton.addEventListener("click", () => {
    const end = shown.t_s.length ? shown.t_s[shown.t_s.length - 1].toFixed(1) : "0";
    downloadText(`gyre-live-window-t${end}s.csv`, traceCsv(shown));
  });

  const unsubscribeRig = ctx.rig.subscribe((rig) => {
    status.update(rig);
    buttons.update(rig);
  });
  const unsubscribeRun = ctx.rig.onRun(status.updateRun);
  void ctx.api
    .runs({ limit: 1 })
    .then((page) => page.items[0] && status.updateRun(page.items[0]))
    .catch(() => undefined);

  return () => {
    window.clearInterval(redrawTimer);
    unsubscribeRig();
    unsubscribeRun();
    camera.stop();
    chart.destroy();
  };
};

function controlButtons(ctx: AppContext, request: () => ExplorationRequest) {
  const start = h(
    "button",
    { class: "primary", testid: "start-exploration", "data-operator": true },
    "Start exploration",
  );
  const stop = h("button", { testid: "stop", "data-operator": true }, "Stop run");
  const reset = h("button", { testid: "reset", "data-operator": true }, "Reset");

  start.addEventListener("click", async () => {
    const run = await ctx.errors.guard("Start exploration", () => ctx.api.startExploration(request()));
    if (run) await ctx.rig.refresh();
  });
  const rigAction = (label: string, call: () => Promise<Rig>) => async () => {
    const rig = await ctx.errors.guard(label, call);
    if (rig) ctx.rig.set(rig);
  };
  stop.addEventListener("click", rigAction("Stop", ctx.api.stop));
  reset.addEventListener("click", rigAction("Reset", ctx.api.reset));

  return {
    element: h("div", { class: "row buttons" }, start, stop, reset),
    update: (rig: Rig) => {
      stop.disabled = rig.run === null || rig.run.status !== "running";
      reset.classList.toggle("attention", rig.mode === "estop");
    },
  };
}
