/**
 * Experiment view: the paper's experiment as one form. The server explores with the paper's schedule, fits
 * α = 0, 1, 2, makes a policy of each model and evaluates them, as a job of its own (it goes on when the page is
 * closed); this view follows the newest experiment (or #/experiment/<id>) by polling, its stages with their
 * progress, Table 1 and Figure 3 filling in as each step completes, and lists the earlier ones.
 */
import { ApiError } from "../api";
import { PerformancePlot, type PolicyPerformance } from "../charts/performance";
import type { View } from "../context";
import { field, h, numberInput, select, tableOr } from "../dom";
import { FieldErrors } from "../field-errors";
import { date, num } from "../format";
import { ProgressBar } from "../progress";
import type { Experiment, ExperimentRequest, ExperimentSummary } from "../types";

// Twice a second while it runs: a quick experiment's steps may come a second apart.
const POLL_MS = 500;
// Table 1's cell of a step not yet done (the server's PENDING).
const PENDING = "…";
// Of Table 1's columns, ours (the rest are the paper's, then the best fixed threshold's).
const OUR_COLUMNS = 6;
const STAGE_TEXT: Record<string, string> = {
  starting: "starting its worker process",
  explore: "exploring with the paper's schedule from rest",
  fit: "fitting α = 0, 1, 2",
  evaluate: "evaluating the policies, the exploration policy and fixed thresholds",
  "refine oracle": "refining the best fixed threshold",
};

/** What a stage counts: an exploration counts its runs (in parallel) or its revolutions. */
function unit(experiment: Experiment | ExperimentSummary, stage: string, total: number): string {
  if (stage === "explore") return total === experiment.settings.runs ? "runs" : "revolutions";
  if (stage === "fit") return "fits";
  return "evaluations";
}

export const experimentView: View = (root, ctx, args) => {
  const seed = numberInput("seed", 0, { min: 0 });
  const size = select("size", [
    ["paper", "paper: 2 runs of k = 1…10, 1000-revolution evaluations"],
    ["quick", "quick: 1 run of k = 1…6, 60-revolution evaluations"],
  ]);
  const errors = new FieldErrors();
  const startButton = h("button", { class: "primary", testid: "start-experiment" }, "Run the experiment");
  const cancelButton = h(
    "button",
    { testid: "cancel-experiment", "data-operator": true, hidden: true },
    "Cancel it",
  );
  const heading = h("h2", { testid: "experiment-heading" }, "No experiment yet");
  const status = h("span", { class: "status", testid: "experiment-status" });
  const progress = new ProgressBar("experiment-progress");
  progress.clear("—");
  const stages = h("ol", { class: "fit-stages", testid: "experiment-stages" });
  const reason = h("p", { class: "field-error", testid: "experiment-error", hidden: true });
  const tableBox = h("div", { class: "table-wrap", testid: "experiment-table1", "data-filled": 0 });
  const exploration = h("p", { class: "muted small", testid: "experiment-exploration" });
  const plotBox = h("div", { class: "chart", testid: "experiment-fig3", "data-policies": 0 });
  const list = h("div", { class: "table-wrap", testid: "experiments-table" });

  root.append(
    h(
      "section",
      { class: "panel" },
      h("h2", {}, "The paper's experiment"),
      h(
        "p",
        { class: "muted small" },
        "Explore with a1ᵏ a0ᵏ a1ᵏ a0¹⁰, fit α = 0, 1, 2 (10 k-means states, 5 seeds), make a policy of " +
          "each model, evaluate each policy, the exploration policy and fixed thresholds from rest: " +
          "gyre reproduce on this server's simulated rig, the same numbers for the same seed. It runs " +
          "off the rig, as fast as the server's spare CPU allows, and goes on when this page is closed.",
      ),
      h(
        "div",
        { class: "row", "data-operator": true },
        errors.attach("seed", field("seed", seed)),
        errors.attach("size", field("size", size)),
        startButton,
      ),
    ),
    h(
      "section",
      { class: "panel" },
      h("div", { class: "panel-head" }, heading, status, cancelButton),
      progress.element,
      stages,
      reason,
    ),
    h("section", { class: "panel" }, h("h2", {}, "Table 1: ours beside the paper's"), tableBox, exploration),
    h(
      "section",
      { class: "panel" },
      h("h2", {}, "Figure 3: R̄ = H̄ − αC̄ of each policy against α"),
      plotBox,
      h(
        "p",
        { class: "muted small" },
        "Each line is a policy's measured H̄ and C̄ extended over α; a dot is a fitted policy's R̄ at its own α.",
      ),
    ),
    h("section", { class: "panel" }, h("h2", {}, "Experiments"), list),
  );
  const plot = new PerformancePlot(plotBox);

  let shown: Experiment | null = null;
  let drawnTable = "";
  let drawnFigure = "";
  let poll: number | undefined;

  const show = (experiment: Experiment) => {
    const wasRunning = shown?.id === experiment.id && shown.status === "running";
    shown = experiment;
    heading.textContent = `Experiment ${experiment.id}: seed ${experiment.seed}, ${experiment.size}`;
    status.textContent = experiment.status;
    status.className = `status ${experiment.status === "done" ? "completed" : experiment.status}`;
    status.dataset.status = experiment.status;
    cancelButton.hidden = experiment.status !== "running";
    const text = STAGE_TEXT[experiment.stage] ?? experiment.stage;
    if (experiment.status === "running")
      progress.set(
        experiment.done,
        experiment.total || null,
        text,
        unit(experiment, experiment.stage, experiment.total),
      );
    else {
      const seconds = experiment.stages.at(-1)?.ended_s;
      const took = seconds === null || seconds === undefined ? "" : ` in ${seconds.toFixed(1)} s`;
      progress.set(
        experiment.done,
        experiment.total || null,
        `${experiment.status}${took}`,
        unit(experiment, experiment.stage, experiment.total),
      );
    }
    progress.element.dataset.stage = experiment.stage;
    stages.replaceChildren(
      ...experiment.stages.map((stage) => {
        const ended = stage.ended_s !== null && stage.ended_s !== undefined;
        const took = ended ? `${((stage.ended_s as number) - stage.started_s).toFixed(1)} s` : "…";
        return h(
          "li",
          { "data-stage": stage.name, "data-ended": ended },
          h("span", { class: "muted" }, took),
          ` ${stage.name}: ${stage.total} ${unit(experiment, stage.name, stage.total)}`,
        );
      }),
    );
    reason.hidden = experiment.error === null;
    reason.textContent = experiment.error ?? "";
    drawTable(experiment);
    drawFigure(experiment);
    if (wasRunning && experiment.status !== "running") void loadList();
  };

  const drawTable = (experiment: Experiment) => {
    const key = JSON.stringify([experiment.table1, experiment.model_ids, experiment.policy_ids]);
    if (key === drawnTable) return;
    drawnTable = key;
    const { columns, rows } = experiment.table1;
    const link = (id: number | null | undefined, href: string, name: string) =>
      id === null || id === undefined ? PENDING : h("a", { href }, `${name} ${id}`);
    const body = rows.map((cells, i) => [
      ...cells.map((cell, j) => h("span", { class: j > 0 && j < OUR_COLUMNS ? "ours" : "" }, cell)),
      link(experiment.model_ids[i], `#/models/${experiment.model_ids[i]}`, "model"),
      link(experiment.policy_ids[i], "#/policies", "policy"),
    ]);
    tableBox.replaceChildren(
      tableOr(
        "nothing yet: the table fills in as the experiment goes",
        [...columns, "model", "policy"],
        body,
        {
          class: "compact table1",
        },
      ),
    );
    const ours = rows.flatMap((cells) => cells.slice(1, OUR_COLUMNS));
    tableBox.dataset.filled = String(ours.filter((cell) => cell !== PENDING).length);
    tableBox.dataset.cells = String(ours.length);
    const results = experiment.results as {
      transitions?: number;
      exploration?: { h_bar: number | null; c_bar: number | null };
    };
    const explored = results.transitions === undefined ? "" : `${results.transitions} transitions explored`;
    const e = results.exploration;
    exploration.textContent = e
      ? `Exploration policy: H̄ ${num(e.h_bar)}, C̄ ${num(e.c_bar)}; ${explored}.`
      : explored;
  };

  const drawFigure = (experiment: Experiment) => {
    const key = JSON.stringify(experiment.figure3);
    if (key === drawnFigure) return;
    drawnFigure = key;
    const policies: PolicyPerformance[] = experiment.figure3
      .filter((line) => line.h_bar !== null && line.c_bar !== null)
      .map((line) => {
        const [hBar, cBar] = [line.h_bar as number, line.c_bar as number];
        const measured = line.alpha === null ? [] : [{ alpha: line.alpha, r_bar: hBar - line.alpha * cBar }];
        return { label: line.label, h_bar: hBar, c_bar: cBar, measured };
      });
    plot.set(policies);
  };

  /** Polls the experiment while it runs, one request at a time, so that answers never cross. */
  const follow = (id: number) => {
    window.clearTimeout(poll);
    poll = window.setTimeout(async () => {
      if (shown?.id !== id || shown.status !== "running") return;
      const experiment = await ctx.api.experiment(id).catch(() => null);
      if (ctx.api.signal?.aborted || shown?.id !== id) return;
      if (experiment) show(experiment);
      follow(id);
    }, POLL_MS);
  };

  async function open(id: number): Promise<void> {
    const experiment = await ctx.errors.guard(`Load experiment ${id}`, () => ctx.api.experiment(id));
    if (!experiment) return;
    show(experiment);
    if (experiment.status === "running") follow(id);
  }

  async function loadList(): Promise<ExperimentSummary[] | undefined> {
    const page = await ctx.errors.guard("Load experiments", () => ctx.api.experiments());
    if (!page) return undefined;
    list.replaceChildren(
      tableOr(
        "no experiments yet",
        ["experiment", "rig", "seed", "size", "status", "stage", "started", ""],
        page.items.map((e) => [
          String(e.id),
          h("span", { class: "rig" }, e.rig),
          String(e.seed),
          e.size,
          h("span", { class: `status ${e.status === "done" ? "completed" : e.status}` }, e.status),
          e.stage,
          date(e.created_at),
          h("a", { href: `#/experiment/${e.id}`, testid: `open-experiment-${e.id}` }, "show"),
        ]),
      ),
    );
    return page.items;
  }

  startButton.addEventListener("click", async () => {
    errors.clear();
    const body: ExperimentRequest = {
      seed: seed.valueAsNumber,
      size: size.value as ExperimentRequest["size"],
    };
    startButton.disabled = true;
    try {
      const started = await ctx.api.startExperiment(body);
      drawnTable = drawnFigure = "";
      show(started);
      follow(started.id);
      void loadList();
    } catch (err) {
      ctx.errors.show("Run the experiment", err);
      if (err instanceof ApiError) errors.show(err.fields);
    } finally {
      startButton.disabled = false;
    }
  });
  cancelButton.addEventListener("click", async () => {
    if (!shown) return;
    const id = shown.id;
    const cancelled = await ctx.errors.guard(`Cancel experiment ${id}`, () => ctx.api.cancelExperiment(id));
    if (cancelled) show(cancelled);
  });

  void (async () => {
    const items = await loadList();
    const id = args[0] ? Number(args[0]) : items?.[0]?.id;
    if (id !== undefined) await open(id);
  })();

  return () => {
    window.clearTimeout(poll);
    plot.destroy();
  };
};
