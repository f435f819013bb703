/**
 * Data view: the runs, and for the chosen runs the Figure 2 transition plot and the state space (H̄ against a
 * second feature), with a model's states over both: boundaries on Figure 2, regions coloured by action in the
 * state space.
 */
import { allPages } from "../api";
import { type StatePoint, StateSpacePlot } from "../charts/state-space";
import { stateGrid, TransitionPlot } from "../charts/transitions";
import type { View } from "../context";
import { field, h, replace } from "../dom";
import { num, seedTheta } from "../format";
import type { FeatureColumn, Model, Run, Transition } from "../types";
import { datasetDownload } from "./dataset-download";
import { runPicker } from "./runs-table";

// The columns a run can record besides H̄, with their units.
const SECOND_FEATURES: [FeatureColumn, string][] = [
  ["phase_cos", "cos of the phase"],
  ["phase_sin", "sin of the phase"],
  ["h_std", "std of H (px)"],
  ["h_slope", "slope of H (px per frame)"],
  ["prev_action", "previous action (0 = a0, 1 = a1)"],
];
// The grid the regions are classified on: fine enough to show a state's shape, small enough to send at once.
const REGION_CELLS = { nx: 120, ny: 60 };

interface RunTransitions {
  run: Run;
  transitions: Transition[];
}

export const dataView: View = (root, ctx) => {
  const summary = h("p", { class: "muted", testid: "fig2-summary" }, "choose runs to plot their transitions");
  const modelSelect = h("select", { name: "model", testid: "select-model" });
  const seedSelect = h("select", { name: "seed", testid: "select-seed" });
  const featureSelect = h("select", { name: "second-feature", testid: "select-second-feature" });
  const plotBox = h("div", { class: "chart", testid: "fig2-plot", "data-points": 0 });
  const stateBox = h("div", { class: "chart", testid: "state-plot", "data-points": 0 });
  const regionsNote = h("p", { class: "muted small", testid: "regions-note" });
  const picker = runPicker(ctx, "runs-table", { onChange: () => void plotSelected(), csv: true });
  const refresh = h("button", { testid: "refresh-runs" }, "Refresh");
  const download = datasetDownload(ctx, picker.selected, picker.element);
  const lerobot = datasetDownload(ctx, picker.selected, picker.element, "lerobot");
  const runs = new Map<number, Run>();
  let models: Model[] = [];
  let loaded: RunTransitions[] = [];
  let plotToken = 0;
  let regionsToken = 0;

  root.append(
    h(
      "section",
      { class: "panel" },
      h("div", { class: "panel-head" }, h("h2", {}, "Runs"), download, lerobot, refresh),
      picker.element,
      h("div", { class: "row" }, field("model states", modelSelect), field("seed", seedSelect)),
    ),
    h(
      "section",
      { class: "panel" },
      h(
        "div",
        { class: "panel-head" },
        h("h2", {}, "Transitions (Figure 2): H̄ before vs H̄ after — a0 'o', a1 '+'"),
      ),
      summary,
      plotBox,
      h(
        "p",
        { class: "muted small" },
        "Points above the diagonal raised the orbit, below it lowered it. " +
          "Dashed lines: the chosen model's state boundaries on H̄ (midpoints between sorted centres); " +
          "diamonds: its centres.",
      ),
    ),
    h(
      "section",
      { class: "panel" },
      h(
        "div",
        { class: "panel-head" },
        h("h2", {}, "State space: H̄ against a second feature, at the start of each transition"),
        field("second feature", featureSelect),
      ),
      stateBox,
      regionsNote,
    ),
  );
  const plot = new TransitionPlot(plotBox);
  const statePlot = new StateSpacePlot(stateBox);

  const chosenModel = () => models.find((m) => String(m.id) === modelSelect.value) ?? null;

  const showStates = () => {
    const model = chosenModel();
    const fit = model?.per_seed[Number(seedSelect.value) || 0];
    plot.setStates(fit ? stateGrid(fit.centers.map((c) => c[0])) : null);
    void showRegions();
  };

  const fillSeeds = () => {
    const model = chosenModel();
    replace(
      seedSelect,
      ...(model
        ? model.per_seed.map((fit, i) =>
            h("option", { value: i }, `seed ${fit.seed ?? i} (θ ${seedTheta(fit)})`),
          )
        : [h("option", { value: 0 }, "—")]),
    );
    seedSelect.disabled = !model;
    showStates();
  };
  modelSelect.addEventListener("change", fillSeeds);
  seedSelect.addEventListener("change", showStates);
  featureSelect.addEventListener("change", () => plotStateSpace());

  /** Offers the second features every chosen run recorded, keeping the choice where it still can be. */
  const fillFeatures = () => {
    const previous = featureSelect.value;
    const offered = SECOND_FEATURES.filter(([column]) =>
      loaded.every(({ run }) => (run.feature_names ?? []).includes(column)),
    );
    replace(featureSelect, ...offered.map(([column, label]) => h("option", { value: column }, label)));
    if (offered.some(([column]) => column === previous)) featureSelect.value = previous;
    featureSelect.disabled = offered.length === 0;
  };

  const secondFeature = () => (featureSelect.value || null) as FeatureColumn | null;

  function plotStateSpace(): void {
    const column = secondFeature();
    const points: StatePoint[] = [];
    if (column) {
      for (const { run, transitions } of loaded) {
        const names = run.feature_names ?? [];
        const [xAt, yAt] = [names.indexOf("h_bar"), names.indexOf(column)];
        for (const t of transitions) {
          const [x, y] = [t.start_features[xAt], t.start_features[yAt]];
          if (t.valid && isFiniteNumber(x) && isFiniteNumber(y)) points.push({ x, y, action: t.action });
        }
      }
    }
    const label = SECOND_FEATURES.find(([c]) => c === column)?.[1] ?? "no second feature recorded";
    stateBox.dataset.y = column ?? "";
    statePlot.setRegions(null);
    statePlot.setPoints(points, label);
    void showRegions();
  }

  /** Asks the server for the chosen seed's states and actions over the plotted extent, and draws them. */
  async function showRegions(): Promise<void> {
    const token = ++regionsToken;
    const model = chosenModel();
    const column = secondFeature();
    if (!model || !column || statePlot.pointCount === 0) {
      statePlot.setRegions(null);
      regionsNote.textContent = model
        ? ""
        : "Choose a model to colour its states by the action it takes there.";
      return;
    }
    const extent = statePlot.extent;
    const seedIndex = Number(seedSelect.value) || 0;
    const regions = await ctx.errors.guard("Load the model's regions", () =>
      ctx.api.regions(model.id, {
        x: "h_bar",
        y: column,
        x_min: extent.x[0],
        x_max: extent.x[1],
        y_min: extent.y[0],
        y_max: extent.y[1],
        seed_index: seedIndex,
        ...REGION_CELLS,
      }),
    );
    if (token !== regionsToken) return;
    statePlot.setRegions(regions ?? null);
    if (!regions) return;
    const held = Object.entries(regions.held).map(([name, value]) => `${name} at ${num(value)}`);
    regionsNote.textContent =
      `Model ${model.id}, seed ${regions.seed ?? "(grid)"}: shaded blue where its policy takes a0, orange where a1; ` +
      "lines are the borders of its states." +
      (held.length ? ` Held: ${held.join(", ")}.` : "") +
      (regions.reads.includes(column)
        ? ""
        : ` Its policy does not read ${column}: its states change along H̄ only.`);
  }

  async function plotSelected(): Promise<void> {
    const ids = picker.selected();
    const token = ++plotToken;
    const answer = await ctx.errors.guard("Load transitions", () =>
      Promise.all(
        ids.map(async (id) => ({
          run: runs.get(id) ?? (await ctx.api.run(id)),
          transitions: await allPages((page) => ctx.api.transitions(id, page)),
        })),
      ),
    );
    if (!answer || token !== plotToken) return;
    loaded = answer;
    for (const { run } of loaded) runs.set(run.id, run);
    const transitions = loaded.flatMap((entry) => entry.transitions);
    const plotted = plot.setTransitions(transitions);
    plotBox.dataset.runs = ids.join(",");
    summary.textContent = ids.length
      ? `runs ${ids.join(", ")}: ${plotted} valid transitions plotted of ${transitions.length} ` +
        `(a0 ${plotBox.dataset.pointsA0}, a1 ${plotBox.dataset.pointsA1})`
      : "choose runs to plot their transitions";
    fillFeatures();
    plotStateSpace();
  }

  async function load(): Promise<void> {
    const page = await picker.load((runs) => {
      const newestExploration = runs.find((run) => run.kind === "exploration");
      return newestExploration ? [newestExploration.id] : [];
    });
    const loadedModels = await ctx.errors.guard("Load models", () => allPages(ctx.api.models));
    if (!page || !loadedModels) return;
    for (const run of page) runs.set(run.id, run);
    models = loadedModels;
    const previous = modelSelect.value;
    replace(
      modelSelect,
      h("option", { value: "" }, "(none)"),
      ...models.map((m) =>
        h(
          "option",
          { value: m.id },
          `model ${m.id}: ${m.features.join(", ")}; α ${m.alpha}, N_s ${m.n_states}, ${m.method}`,
        ),
      ),
    );
    modelSelect.value = models.some((m) => String(m.id) === previous) ? previous : "";
    fillSeeds();
    await plotSelected();
  }

  refresh.addEventListener("click", () => void load());
  void load();
  return () => {
    plot.destroy();
    statePlot.destroy();
  };
};

function isFiniteNumber(value: number | null | undefined): value is number {
  return value !== null && value !== undefined && Number.isFinite(value);
}
