/**
 * The sliders of the Calibration view: one per vision threshold, each with a numeric input that follows it
 * (and may be typed past the slider's range, up to what the server accepts).
 */
import { h } from "../dom";
import type { VisionThresholds } from "../types";

type Name = keyof VisionThresholds;

interface Spec {
  name: Name;
  label: string;
  rule: string;
  min: number;
  max: number;
  /** The slider's top when it is below what the server accepts (the numeric input goes up to `max`). */
  sliderMax?: number;
}

/** Ranges as in app/vision/thresholds.py. */
const SPECS: Spec[] = [
  { name: "min_brightness", label: "min brightness", rule: "bright: max(R, G) ≥", min: 0, max: 255 },
  { name: "ball_margin", label: "ball margin", rule: "ball: bright and G − R ≥", min: 1, max: 255 },
  { name: "max_ball_blue", label: "max ball blue", rule: "ball: and B ≤", min: 0, max: 255 },
  { name: "patch_margin", label: "patch margin", rule: "patch: bright and R − G ≥", min: 1, max: 255 },
  {
    name: "min_blob_px",
    label: "min blob (px)",
    rule: "blobs smaller are noise",
    min: 1,
    max: 100_000,
    sliderMax: 1000,
  },
];

export const THRESHOLD_NAMES: Name[] = SPECS.map((spec) => spec.name);

export interface ThresholdSliders {
  element: HTMLElement;
  values: () => VisionThresholds;
  set: (values: VisionThresholds) => void;
  /** Called on every move of a slider or edit of an input. */
  onInput: (listener: () => void) => void;
}

export function thresholdSliders(): ThresholdSliders {
  const listeners: (() => void)[] = [];
  const changed = () => listeners.forEach((listener) => listener());
  const rows = SPECS.map((spec) => {
    const slider = h("input", {
      type: "range",
      name: spec.name,
      min: spec.min,
      max: spec.sliderMax ?? spec.max,
      step: 1,
      testid: `slider-${spec.name}`,
      "aria-label": spec.label,
      disabled: true,
    });
    const input = h("input", {
      type: "number",
      name: `${spec.name}_value`,
      min: spec.min,
      max: spec.max,
      step: 1,
      testid: `input-${spec.name}`,
      "aria-label": `${spec.label} value`,
      disabled: true,
    });
    slider.addEventListener("input", () => {
      input.value = slider.value;
      changed();
    });
    input.addEventListener("input", () => {
      if (input.value !== "") slider.value = input.value;
      changed();
    });
    const element = h(
      "div",
      { class: "threshold", testid: `threshold-${spec.name}` },
      h("label", { class: "threshold-label" }, spec.label, h("span", { class: "muted small" }, spec.rule)),
      slider,
      input,
    );
    return { spec, slider, input, element };
  });

  return {
    element: h("div", { class: "thresholds", "data-operator": true }, ...rows.map((row) => row.element)),
    values: () =>
      Object.fromEntries(
        rows.map(({ spec, input }) => [spec.name, input.value === "" ? NaN : Number(input.value)]),
      ) as unknown as VisionThresholds,
    set: (values) => {
      for (const { spec, slider, input } of rows) {
        input.value = String(values[spec.name]);
        slider.value = String(values[spec.name]);
        slider.disabled = input.disabled = false;
      }
      changed();
    },
    onInput: (listener) => listeners.push(listener),
  };
}
