/**
 * The exploration schedule chooser: paper (a1^k a0^k a1^k a0^10), random, or an explicit plan, with
 * parameters.
 */
import { field, h, numberInput, replace, select } from "../dom";
import type { ExplorationRequest } from "../types";

type Schedule = ExplorationRequest["schedule"];

export function explorationForm(): { element: HTMLElement; request: () => ExplorationRequest } {
  const schedule = select("schedule", [
    ["paper", "paper: a1ᵏ a0ᵏ a1ᵏ a0¹⁰, k = k_min…k_max"],
    ["random", "random: a1 with probability p_a1"],
    ["plan", "plan: explicit sequence"],
  ]);
  const inputs = {
    runs: numberInput("runs", 2, { min: 1 }),
    k_min: numberInput("k_min", 1, { min: 1 }),
    k_max: numberInput("k_max", 10, { min: 1 }),
    revolutions: numberInput("revolutions", 200, { min: 1 }),
    p_a1: numberInput("p_a1", 0.5, { min: 0, max: 1, step: 0.05 }),
    seed: numberInput("seed", 0, { min: 0 }),
    plan: h("input", { type: "text", name: "plan", value: "a1*20,a0*15", testid: "input-plan", size: 24 }),
  };
  const paramsBox = h("div", { class: "row" });
  const fieldsFor: Record<Schedule, HTMLElement[]> = {
    paper: [field("runs", inputs.runs), field("k_min", inputs.k_min), field("k_max", inputs.k_max)],
    random: [
      field("revolutions", inputs.revolutions),
      field("p_a1", inputs.p_a1),
      field("seed", inputs.seed),
    ],
    plan: [field("plan", inputs.plan)],
  };
  const showFields = () => replace(paramsBox, ...fieldsFor[schedule.value as Schedule]);
  schedule.addEventListener("change", showFields);
  showFields();

  const request = (): ExplorationRequest => {
    switch (schedule.value as Schedule) {
      case "paper":
        return {
          schedule: "paper",
          runs: inputs.runs.valueAsNumber,
          k_min: inputs.k_min.valueAsNumber,
          k_max: inputs.k_max.valueAsNumber,
        };
      case "random":
        return {
          schedule: "random",
          revolutions: inputs.revolutions.valueAsNumber,
          p_a1: inputs.p_a1.valueAsNumber,
          seed: inputs.seed.valueAsNumber,
        };
      case "plan":
        return { schedule: "plan", plan: inputs.plan.value.trim() };
    }
  };
  return {
    element: h("div", { class: "row", "data-operator": true }, field("schedule", schedule), paramsBox),
    request,
  };
}
