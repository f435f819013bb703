/**
 * Models view: the fit form (runs, α, N_s, method, seeds) with progress, the fitted models, and one model's
 * page.
 */
import { api } from "../api";
import type { AppContext, View } from "../context";
import { field, h, numberInput, select, table } from "../dom";
import { date, num, theta } from "../format";
import { ProgressBar } from "../progress";
import { Pager } from "../pager";
import type { ModelsPage } from "../types";
import { modelPage } from "./model-page";
import { runPicker } from "./runs-table";

export const modelsView: View = (root, ctx, args) => {
  if (args[0]) return showModel(root, ctx, Number(args[0]));
  const picker = runPicker(ctx, "fit-runs", { kind: "exploration" });
  const alpha = numberInput("alpha", 1, { min: 0, step: "any" });
  const nStates = numberInput("n_states", 10, { min: 1 });
  const method = select("method", [
    ["kmeans", "k-means (LVQ)"],
    ["uniform", "uniform"],
  ]);
  const seeds = h("input", {
    type: "text",
    name: "seeds",
    value: "0,1,2,3,4",
    testid: "input-seeds",
    size: 12,
  });
  const fitButton = h("button", { class: "primary", testid: "fit-model" }, "Fit model");
  const progress = new ProgressBar("fit-progress");
  progress.clear("idle");
  const list = h("div", { class: "table-wrap", testid: "models-table" });
  const pager = new Pager("models-pager", "models", () => void loadModels());

  root.append(
    h(
      "section",
      { class: "panel" },
      h("h2", {}, "Fit a model"),
      h("p", { class: "muted small" }, "Exploration runs whose transitions ground the states:"),
      picker.element,
      h(
        "div",
        { class: "row", "data-operator": true },
        field("α", alpha),
        field("N_s", nStates),
        field("method", method),
        field("seeds", seeds),
        fitButton,
      ),
      progress.element,
    ),
    h("section", { class: "panel" }, h("h2", {}, "Models"), list, pager.element),
  );

  let fitTimer: number | undefined;
  fitButton.addEventListener("click", async () => {
    const started = performance.now();
    fitButton.disabled = true;
    progress.busy("fitting…");
    fitTimer = window.setInterval(
      () => progress.busy(`fitting… ${((performance.now() - started) / 1000).toFixed(0)} s`),
      500,
    );
    const model = await ctx.errors.guard("Fit model", () =>
      api.fitModel({
        run_ids: picker.selected(),
        alpha: alpha.valueAsNumber,
        n_states: nStates.valueAsNumber,
        method: method.value as "kmeans" | "uniform",
        seeds: seeds.value
          .split(/[\s,]+/)
          .filter(Boolean)
          .map(Number),
      }),
    );
    window.clearInterval(fitTimer);
    fitButton.disabled = false;
    if (!model) {
      progress.clear("fit refused");
      return;
    }
    progress.clear(`model ${model.id} fitted in ${((performance.now() - started) / 1000).toFixed(1)} s`);
    window.location.hash = `#/models/${model.id}`;
  });

  const showModels = (page: ModelsPage) => {
    pager.show(page);
    const models = page.items;
    list.replaceChildren(
      models.length
        ? table(
            ["model", "fitted", "runs", "α", "N_s", "method", "θ", "R̂", "transitions", ""],
            models.map((m) => [
              String(m.id),
              date(m.created_at),
              m.run_ids.join(", "),
              String(m.alpha),
              String(m.n_states),
              m.method,
              theta(m.theta, m.theta_is_infinite),
              num(m.r_hat),
              String(m.transitions_used),
              h("a", { href: `#/models/${m.id}`, testid: `open-model-${m.id}` }, "open"),
            ]),
          )
        : h("p", { class: "muted" }, "no models yet"),
    );
  };
  async function loadModels(): Promise<void> {
    const page = await ctx.errors.guard("Load models", () => api.models({ offset: pager.offset }));
    if (page) showModels(page);
  }

  void picker.load((explorations) => {
    const newest = explorations.find((run) => run.status !== "running");
    return newest ? [newest.id] : [];
  });
  void loadModels();

  return () => window.clearInterval(fitTimer);
};

function showModel(root: HTMLElement, ctx: AppContext, id: number): () => void {
  root.append(h("p", {}, h("a", { href: "#/models" }, "← all models")));
  void (async () => {
    const model = await ctx.errors.guard(`Load model ${id}`, () => api.model(id));
    if (model) root.append(modelPage(model));
  })();
  return () => undefined;
}
