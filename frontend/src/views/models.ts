/**
 * Models view: the fit form (runs, features, grounding, α, N_s, seeds) with the fit's stages as they go and the
 * model it fitted, the fitted models, and one model's page.
 */
import { ApiError } from "../api";
import type { AppContext, View } from "../context";
import { field, h, numberInput, select } from "../dom";
import { FieldErrors } from "../field-errors";
import { describeStage, runFitJob } from "../fit-job";
import { ProgressBar } from "../progress";
import type { FitJob, FitRequest, Model, Run } from "../types";
import { FeaturePicker } from "./feature-picker";
import { modelPage } from "./model-page";
import { modelsList } from "./models-list";
import { runPicker } from "./runs-table";

const ELAPSED_TICK_MS = 200;

export const modelsView: View = (root, ctx, args) => {
  if (args[0]) return showModel(root, ctx, Number(args[0]));
  const runs = new Map<number, Run>();
  const features = new FeaturePicker();
  const picker = runPicker(ctx, "fit-runs", { kind: "exploration", onChange: () => void showRunFeatures() });
  const alpha = numberInput("alpha", 1, { min: 0, step: "any" });
  const nStates = numberInput("n_states", 10, { min: 1 });
  const method = select("method", [
    ["kmeans", "k-means (LVQ) on the standardised features"],
    ["uniform", "uniform H̄ grid"],
    ["product", "k-means × the previous action (product)"],
  ]);
  const seeds = h("input", {
    type: "text",
    name: "seeds",
    value: "0,1,2,3,4",
    testid: "input-seeds",
    size: 12,
  });
  const errors = new FieldErrors();
  const fitButton = h("button", { class: "primary", testid: "fit-model" }, "Fit model");
  const progress = new ProgressBar("fit-progress");
  progress.clear("idle");
  const stages = h("ol", { class: "fit-stages", testid: "fit-stages" });
  const fitted = h("section", { class: "panel", testid: "fitted-model", hidden: true });
  const models = modelsList(ctx);

  root.append(
    h(
      "section",
      { class: "panel" },
      h("h2", {}, "Fit a model"),
      h("p", { class: "muted small" }, "Exploration runs whose transitions ground the states:"),
      errors.attach("run_ids", picker.element),
      h("div", { class: "row" }, errors.attach("features", field("state features", features.element))),
      h(
        "div",
        { class: "row", "data-operator": true },
        errors.attach("method", field("grounding", method)),
        errors.attach("alpha", field("α", alpha)),
        errors.attach("n_states", field("N_s", nStates)),
        errors.attach("seeds", field("seeds", seeds)),
        fitButton,
      ),
      progress.element,
      stages,
    ),
    fitted,
    h("section", { class: "panel" }, h("h2", {}, "Models"), models.element),
  );

  fitButton.addEventListener("click", () => void fit());

  function request(): FitRequest {
    return {
      run_ids: picker.selected(),
      alpha: alpha.valueAsNumber,
      n_states: nStates.valueAsNumber,
      method: method.value as FitRequest["method"],
      seeds: seeds.value
        .split(/[\s,]+/)
        .filter(Boolean)
        .map(Number),
      features: features.selected(),
    };
  }

  async function fit(): Promise<void> {
    const started = performance.now();
    const elapsed = () => `${((performance.now() - started) / 1000).toFixed(1)} s`;
    let job: FitJob | null = null;
    const draw = () => {
      if (job) progress.set(job.done, job.total || null, `${describeStage(job)} · ${elapsed()}`, "stages");
    };
    const onUpdate = (update: FitJob) => {
      const isNewStage = update.stage !== job?.stage;
      job = update;
      draw();
      if (isNewStage && (update.done > 0 || update.status !== "running")) {
        stages.append(
          h("li", { "data-done": update.done }, h("span", { class: "muted" }, elapsed()), " ", update.stage),
        );
      }
    };
    fitButton.disabled = true;
    ctx.errors.clear();
    errors.clear();
    stages.replaceChildren();
    fitted.hidden = true;
    progress.clear("starting the fit…");
    const ticker = window.setInterval(draw, ELAPSED_TICK_MS);
    let last: FitJob | null;
    try {
      last = await runFitJob(ctx.api, ctx.live, request(), onUpdate);
    } catch (err) {
      ctx.errors.show("Fit model", err);
      if (err instanceof ApiError) errors.show(err.fields);
      progress.clear("fit refused");
      return;
    } finally {
      window.clearInterval(ticker);
      fitButton.disabled = false;
    }
    if (last === null) return;
    if (last.status === "failed" || last.model_id === null || last.model_id === undefined) {
      const message = last.error ?? "the fit failed";
      ctx.errors.show("Fit model", new Error(message));
      if (last.error_field) errors.show(new Map([[last.error_field, message]]));
      progress.set(last.done, last.total || null, `failed after ${elapsed()}`, "stages");
      return;
    }
    progress.set(last.done, last.total, `model ${last.model_id} fitted in ${elapsed()}`, "stages");
    const modelId = last.model_id;
    const model = await ctx.errors.guard("Load model", () => ctx.api.model(modelId));
    if (model) showFitted(model);
    void models.load();
  }

  const showFitted = (model: Model) => {
    fitted.replaceChildren(
      h(
        "div",
        { class: "panel-head" },
        h("h2", {}, `Fitted: model ${model.id}`),
        h("a", { href: `#/models/${model.id}`, testid: "open-fitted-model" }, "its page"),
      ),
      modelPage(model),
    );
    fitted.hidden = false;
  };

  /** Offers the features that the chosen runs recorded (fetching the runs not on the page shown). */
  async function showRunFeatures(): Promise<void> {
    const unknown = picker.selected().filter((id) => !runs.has(id));
    if (unknown.length) {
      const loaded = await ctx.errors.guard("Load runs", () =>
        Promise.all(unknown.map((id) => ctx.api.run(id))),
      );
      for (const run of loaded ?? []) runs.set(run.id, run);
    }
    features.showRuns(picker.selected().flatMap((id) => runs.get(id) ?? []));
  }

  void (async () => {
    const page = await picker.load((explorations) => {
      const newest = explorations.find((run) => run.status !== "running");
      return newest ? [newest.id] : [];
    });
    for (const run of page ?? []) runs.set(run.id, run);
    await showRunFeatures();
  })();
  void models.load();

  return () => undefined;
};

function showModel(root: HTMLElement, ctx: AppContext, id: number): () => void {
  root.append(h("p", {}, h("a", { href: "#/models" }, "← all models")));
  void (async () => {
    const model = await ctx.errors.guard(`Load model ${id}`, () => ctx.api.model(id));
    if (model) root.append(modelPage(model));
  })();
  return () => undefined;
}
