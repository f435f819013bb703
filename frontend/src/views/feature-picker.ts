/**
 * The fit form's feature picker: H̄ always (the reward is H̄), and the features the chosen runs recorded (each run
 * carries its `feature_names`); a feature only some of them recorded is offered with the runs that lack it.
 */
import { h } from "../dom";
import type { FeatureName, Run } from "../types";

// The recorded columns of each feature a fit can name (app/vision/features.py FEATURE_GROUPS).
const FEATURE_COLUMNS: Record<FeatureName, string[]> = {
  h_bar: ["h_bar"],
  h_std: ["h_std"],
  phase: ["phase_cos", "phase_sin"],
  h_slope: ["h_slope"],
  prev_action: ["prev_action"],
};
const FEATURE_LABELS: Record<FeatureName, string> = {
  h_bar: "H̄",
  h_std: "std of H",
  phase: "phase (cos, sin)",
  h_slope: "slope of H",
  prev_action: "previous action",
};
const FEATURES = Object.keys(FEATURE_COLUMNS) as FeatureName[];

interface Choice {
  box: HTMLInputElement;
  note: HTMLSpanElement;
  label: HTMLLabelElement;
}

export class FeaturePicker {
  readonly element: HTMLDivElement;
  private readonly choices = new Map<FeatureName, Choice>();

  constructor() {
    this.element = h("div", { class: "feature-picker", testid: "feature-picker" });
    for (const feature of FEATURES) {
      const box = h("input", {
        type: "checkbox",
        name: "features",
        value: feature,
        testid: `feature-${feature}`,
        checked: feature === "h_bar",
        disabled: feature === "h_bar",
      });
      const note = h("span", { class: "muted small", testid: `feature-note-${feature}` });
      const label = h("label", { class: "check" }, box, FEATURE_LABELS[feature], note);
      this.choices.set(feature, { box, note, label });
      this.element.append(label);
    }
  }

  /** Offers the features of `runs` (the chosen runs; none chosen: every feature). */
  showRuns(runs: Run[]): void {
    for (const [feature, { box, note, label }] of this.choices) {
      if (feature === "h_bar") continue;
      const lacking = runs.filter(
        (run) => !FEATURE_COLUMNS[feature].every((c) => (run.feature_names ?? []).includes(c)),
      );
      const offered = runs.length === 0 || lacking.length < runs.length;
      box.disabled = !offered;
      if (!offered) box.checked = false;
      label.classList.toggle("unavailable", !offered);
      note.textContent = !offered
        ? " (not recorded)"
        : lacking.length
          ? ` (not in run ${lacking.map((run) => run.id).join(", ")})`
          : "";
    }
  }

  selected(): FeatureName[] {
    return FEATURES.filter((feature) => this.choices.get(feature)?.box.checked);
  }
}
