/**
 * Data view: the runs, and for the chosen runs the Figure 2 transition plot with a model's states over it.
 */
import { allPages, api } from "../api";
import { stateGrid, TransitionPlot } from "../charts/transitions";
import type { View } from "../context";
import { field, h, replace } from "../dom";
import { seedTheta } from "../format";
import type { Model, Transition } from "../types";
import { datasetDownload } from "./dataset-download";
import { runPicker } from "./runs-table";

export const dataView: View = (root, ctx) => {
  const summary = h("p", { class: "muted", testid: "fig2-summary" }, "choose runs to plot their transitions");
  const modelSelect = h("select", { name: "model", testid: "select-model" });
  const seedSelect = h("select", { name: "seed", testid: "select-seed" });
  const plotBox = h("div", { class: "chart", testid: "fig2-plot", "data-points": 0 });
  const picker = runPicker(ctx, "runs-table", { onChange: () => void plotSelected(), csv: true });
  const refresh = h("button", { testid: "refresh-runs" }, "Refresh");
  const download = datasetDownload(ctx, picker.selected, picker.element);
  let models: Model[] = [];
  let plotToken = 0;

  root.append(
    h(
      "section",
      { class: "panel" },
      h("div", { class: "panel-head" }, h("h2", {}, "Runs"), download, refresh),
      picker.element,
    ),
    h(
      "section",
      { class: "panel" },
      h(
        "div",
        { class: "panel-head" },
        h("h2", {}, "Transitions (Figure 2): H̄ before vs H̄ after — a0 'o', a1 '+'"),
        h("div", { class: "row" }, field("model states", modelSelect), field("seed", seedSelect)),
      ),
      summary,
      plotBox,
      h(
        "p",
        { class: "muted small" },
        "Points above the diagonal raised the orbit, below it lowered it. " +
          "Dashed lines: the chosen model's state boundaries (midpoints between sorted centres); " +
          "diamonds: its centres.",
      ),
    ),
  );
  const plot = new TransitionPlot(plotBox);

  const chosenModel = () => models.find((m) => String(m.id) === modelSelect.value) ?? null;

  const showStates = () => {
    const model = chosenModel();
    const fit = model?.per_seed[Number(seedSelect.value) || 0];
    plot.setStates(fit ? stateGrid(fit.centers.map((c) => c[0])) : null);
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

  async function plotSelected(): Promise<void> {
    const ids = picker.selected();
    const token = ++plotToken;
    const loaded = await ctx.errors.guard("Load transitions", () =>
      Promise.all(ids.map((id) => allPages((page) => api.transitions(id, page)))),
    );
    if (!loaded || token !== plotToken) return;
    const transitions: Transition[] = loaded.flat();
    const plotted = plot.setTransitions(transitions);
    plotBox.dataset.runs = ids.join(",");
    summary.textContent = ids.length
      ? `runs ${ids.join(", ")}: ${plotted} valid transitions plotted of ${transitions.length} ` +
        `(a0 ${plotBox.dataset.pointsA0}, a1 ${plotBox.dataset.pointsA1})`
      : "choose runs to plot their transitions";
  }

  async function load(): Promise<void> {
    const runs = await picker.load((runs) => {
      const newestExploration = runs.find((run) => run.kind === "exploration");
      return newestExploration ? [newestExploration.id] : [];
    });
    const loadedModels = await ctx.errors.guard("Load models", () => allPages(api.models));
    if (!runs || !loadedModels) return;
    models = loadedModels;
    const previous = modelSelect.value;
    replace(
      modelSelect,
      h("option", { value: "" }, "(none)"),
      ...models.map((m) =>
        h("option", { value: m.id }, `model ${m.id}: α ${m.alpha}, N_s ${m.n_states}, ${m.method}`),
      ),
    );
    modelSelect.value = models.some((m) => String(m.id) === previous) ? previous : "";
    fillSeeds();
    await plotSelected();
  }

  refresh.addEventListener("click", () => void load());
  void load();
  return () => plot.destroy();
};
