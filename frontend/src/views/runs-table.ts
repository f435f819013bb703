/**
 * A page of runs with a checkbox per run, every rig's or one rig's, shared by the Data view and the
 * model-fit form. Each run's id opens its page (#/runs/<id>).
 */
import { urls } from "../api";
import type { AppContext } from "../context";
import { h, tableOr } from "../dom";
import { date, num, params, revolutions } from "../format";
import { Pager } from "../pager";
import type { Run } from "../types";
import { RigFilter } from "./rig-filter";

export interface RunPicker {
  element: HTMLElement;
  /** The checked runs, on whichever page each was checked. */
  selected: () => number[];
  /**
   * Fetches and draws the page shown (the newest at first); when nothing is checked yet, checks
   * `preselect`'s pick of its runs. The page's runs, or undefined when the server refused.
   */
  load: (preselect?: (runs: Run[]) => number[]) => Promise<Run[] | undefined>;
}

interface Options {
  /** Called with the checked run ids whenever a box is toggled. */
  onChange?: (ids: number[]) => void;
  csv?: boolean;
  evaluation?: boolean;
  /** Only runs of this kind are listed (of each page). */
  kind?: Run["kind"];
}

export function runPicker(ctx: AppContext, testid: string, opts: Options = {}): RunPicker {
  const tableBox = h("div", { class: "table-wrap", testid });
  const checked = new Set<number>();
  const pager = new Pager(`${testid}-pager`, "runs", () => void load());
  const rigFilter = new RigFilter(ctx, `${testid}-rig`, () => {
    pager.offset = 0;
    void load();
  });

  const draw = (runs: Run[]) => {
    const ownRig = ctx.rig.current?.rig_name;
    const headers = [
      "",
      "run",
      "rig",
      "kind",
      "status",
      "schedule / policy",
      "revolutions",
      "started",
      "ended",
    ];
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
        opts.onChange?.([...checked]);
      });
      const cells: (Node | string)[] = [
        box,
        h("a", { href: `#/runs/${run.id}`, testid: `open-run-${run.id}` }, String(run.id)),
        h(
          "span",
          {
            class: run.rig === ownRig ? "rig own" : "rig",
            testid: `run-rig-${run.id}`,
            title: run.rig === ownRig ? "this server's rig" : "another server's rig: shown, not driven here",
          },
          run.rig,
        ),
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
          h("a", { href: urls.transitionsCsv(run.id), download: `run-${run.id}-transitions.csv` }, "CSV"),
        );
      }
      return cells;
    });
    tableBox.replaceChildren(tableOr("no runs yet", headers, rows, { class: "runs" }));
  };

  async function load(preselect?: (runs: Run[]) => number[]): Promise<Run[] | undefined> {
    const [page] = await Promise.all([
      ctx.errors.guard("Load runs", () => ctx.api.runs({ offset: pager.offset, rig: rigFilter.rig })),
      rigFilter.load(),
    ]);
    if (!page) return undefined;
    pager.show(page);
    const runs = opts.kind ? page.items.filter((run) => run.kind === opts.kind) : page.items;
    if (checked.size === 0 && preselect) for (const id of preselect(runs)) checked.add(id);
    draw(runs);
    return runs;
  }

  const element = h("div", {}, h("div", { class: "row" }, rigFilter.element), tableBox, pager.element);
  return { element, selected: () => [...checked], load };
}
