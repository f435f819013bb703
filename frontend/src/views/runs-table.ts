/** A table of runs with a checkbox per run, shared by the Data view and the model-fit form. */
import { api } from "../api";
import { h, table } from "../dom";
import { date, num, params, revolutions } from "../format";
import type { Run } from "../types";

export interface RunPicker {
  element: HTMLElement;
  selected: () => number[];
  setRuns: (runs: Run[], preselect: number[]) => void;
}

/** `onChange` is called with the checked run ids whenever a box is toggled. */
export function runPicker(
  testid: string,
  onChange: (ids: number[]) => void = () => undefined,
  opts: { csv?: boolean; evaluation?: boolean } = {},
): RunPicker {
  const element = h("div", { class: "table-wrap", testid });
  const checked = new Set<number>();

  const setRuns = (runs: Run[], preselect: number[]) => {
    checked.clear();
    for (const id of preselect) checked.add(id);
    const headers = ["", "run", "kind", "status", "schedule / policy", "revolutions", "started", "ended"];
    if (opts.evaluation) headers.push("α", "H̄", "C̄", "R̄");
    if (opts.csv) headers.push("transitions");
    const rows = runs.map((run) => {
      const box = h("input", {
        type: "checkbox",
        value: run.id,
        testid: `run-check-${run.id}`,
        checked: checked.has(run.id),
      });
      box.addEventListener("change", () => {
        if (box.checked) checked.add(run.id);
        else checked.delete(run.id);
        onChange([...checked]);
      });
      const cells: (Node | string)[] = [
        box,
        String(run.id),
        run.kind,
        h("span", { class: `status ${run.status}` }, run.status),
        run.kind === "exploration"
          ? `${run.schedule ?? ""} ${params(run.params)}`
          : `policy ${run.policy_id ?? "—"}`,
        revolutions(run.revolutions_done, run.revolutions_planned),
        date(run.started_at),
        date(run.ended_at),
      ];
      if (opts.evaluation) cells.push(num(run.alpha), num(run.h_bar), num(run.c_bar), num(run.r_bar));
      if (opts.csv) {
        cells.push(
          h("a", { href: api.transitionsCsvUrl(run.id), download: `run-${run.id}-transitions.csv` }, "CSV"),
        );
      }
      return cells;
    });
    element.replaceChildren(
      runs.length ? table(headers, rows, { class: "runs" }) : h("p", { class: "muted" }, "no runs yet"),
    );
  };

  return { element, selected: () => [...checked], setRuns };
}
