/**
 * Calibration view: sliders for the vision thresholds, the camera beside the live mask of the pixels they
 * classify, the detection result, and saving them to the server (applied to the loop at once).
 */
import { urls } from "../api";
import type { View } from "../context";
import { h } from "../dom";
import { num } from "../format";
import type { Detection, VisionThresholds } from "../types";
import { cameraPanel } from "./camera";
import { THRESHOLD_NAMES, thresholdSliders } from "./threshold-sliders";

type SaveState = "loading" | "current" | "dirty" | "saving" | "saved";

const STATE_TEXT: Record<SaveState, string> = {
  loading: "loading…",
  current: "in use by the loop",
  dirty: "unsaved changes: the loop still uses the saved values",
  saving: "saving…",
  saved: "saved",
};

export const calibrationView: View = (root, ctx) => {
  const camera = cameraPanel();
  const mask = cameraPanel({
    url: urls.mask,
    testid: "mask",
    alt: "the newest frame with ball pixels cyan and patch pixels magenta",
    waiting: "waiting for the mask…",
    missing: "no mask image (retrying)",
  });
  const sliders = thresholdSliders();
  const saveButton = h("button", { class: "primary", testid: "save-thresholds", disabled: true }, "Save");
  const resetButton = h(
    "button",
    {
      testid: "reset-thresholds",
      disabled: true,
      title: "put back the values loaded when this view opened (Save applies them)",
    },
    "Reset to loaded",
  );
  const saveStatus = h("span", { class: "muted save-status", testid: "save-status" });
  const detection = detectionFacts();

  root.append(
    h(
      "div",
      { class: "calibration-grid" },
      h(
        "div",
        { class: "two-col calibration-images" },
        h("section", { class: "panel" }, h("h2", {}, "Camera"), camera.element),
        h(
          "section",
          { class: "panel" },
          h("h2", {}, "Mask"),
          mask.element,
          h(
            "div",
            { class: "muted small legend" },
            h("span", { class: "swatch ball" }),
            "ball pixels ",
            h("span", { class: "swatch patch" }),
            "patch pixels, with their centroids and H",
          ),
        ),
      ),
      h(
        "div",
        { class: "calibration-side" },
        h(
          "section",
          { class: "panel" },
          h("h2", {}, "Thresholds"),
          sliders.element,
          h("div", { class: "row buttons", "data-operator": true }, saveButton, resetButton, saveStatus),
          h(
            "p",
            { class: "muted small" },
            "Saved thresholds apply to the next frame and are kept in the database " +
              "(they override the rig file's [vision] on the next start).",
          ),
        ),
        h("section", { class: "panel" }, h("h2", {}, "Detection"), detection.element),
      ),
    ),
  );

  let loaded: VisionThresholds | null = null;
  let saved: VisionThresholds | null = null;
  let justSaved = false;
  let saving = false;

  const showState = () => {
    const values = sliders.values();
    const state: SaveState = saving
      ? "saving"
      : saved === null
        ? "loading"
        : !same(values, saved)
          ? "dirty"
          : justSaved
            ? "saved"
            : "current";
    saveStatus.textContent = STATE_TEXT[state];
    saveStatus.dataset.state = state;
    saveButton.disabled = saving || saved === null;
    resetButton.disabled = saving || loaded === null || same(values, loaded);
  };
  sliders.onInput(() => {
    justSaved = false;
    showState();
  });

  saveButton.addEventListener("click", async () => {
    saving = true;
    showState();
    const stored = await ctx.errors.guard("Save thresholds", () => ctx.api.saveThresholds(sliders.values()));
    saving = false;
    if (stored) {
      saved = stored;
      sliders.set(stored);
      justSaved = true;
    }
    showState();
  });
  resetButton.addEventListener("click", () => {
    if (loaded) sliders.set(loaded);
  });

  const unsubscribe = ctx.rig.subscribe((rig) => detection.update(rig.last_detection));

  void ctx.errors
    .guard("Load thresholds", ctx.api.thresholds)
    .then((values) => {
      if (!values) return;
      loaded = saved = values;
      sliders.set(values);
    })
    .finally(showState);

  return () => {
    unsubscribe();
    camera.stop();
    mask.stop();
  };
};

function same(a: VisionThresholds, b: VisionThresholds): boolean {
  return THRESHOLD_NAMES.every((name) => a[name] === b[name]);
}

/** The last detection of the loop (GET /api/rig `last_detection`), with its parts as data attributes. */
function detectionFacts(): { element: HTMLElement; update: (d: Detection | null) => void } {
  const status = h("dd", { testid: "detection-status" }, "—");
  const ball = h("dd", { testid: "detection-ball" }, "—");
  const patch = h("dd", { testid: "detection-patch" }, "—");
  const hPx = h("dd", { testid: "detection-h" }, "—");
  const reason = h("dd", { testid: "detection-reason" }, "—");
  const element = h(
    "dl",
    { class: "facts narrow detection", testid: "calibration-detection" },
    h("dt", {}, "result"),
    status,
    h("dt", {}, "H"),
    hPx,
    h("dt", {}, "ball"),
    ball,
    h("dt", {}, "patch"),
    patch,
    h("dt", {}, "reason"),
    reason,
  );
  return {
    element,
    update: (d) => {
      element.dataset.ok = d ? String(d.ok) : "";
      status.textContent = d ? (d.ok ? "ok" : "failed") : "no detection yet";
      status.className = d ? (d.ok ? "ok" : "failed") : "";
      ball.textContent = pixel(d?.ball ?? null);
      patch.textContent = pixel(d?.patch ?? null);
      hPx.textContent = d?.h === null || d?.h === undefined ? "—" : `${num(d.h)} px`;
      reason.textContent = d?.reason ?? "—";
      element.dataset.ball = String(d?.ball !== null && d?.ball !== undefined);
      element.dataset.patch = String(d?.patch !== null && d?.patch !== undefined);
    },
  };
}

function pixel(point: number[] | null): string {
  return point ? point.map((v) => v.toFixed(1)).join(", ") : "not found";
}
