/**
 * One model's page: centres, counts per (state, action) with low-count warnings, P heat maps, policy, θ, R̂,
 * bias, and its provenance (the rigs, code and inputs of the fit).
 */
import { heatmap } from "../charts/heatmap";
import { h, replace, table } from "../dom";
import { date, num, seedTheta, theta } from "../format";
import type { Model, SeedFit } from "../types";
import { provenancePanel } from "./provenance";

const LOW_COUNT = 3;
const ACTIONS = ["a0", "a1"];

export function modelPage(model: Model): HTMLElement {
  const seedTabs = h("div", { class: "row tabs", testid: "seed-tabs" });
  const seedBox = h("div", {});
  const show = (index: number) => {
    for (const [i, tab] of [...seedTabs.children].entries()) tab.classList.toggle("active", i === index);
    replace(seedBox, seedSection(model.per_seed[index]));
  };
  model.per_seed.forEach((fit, i) => {
    const name = `seed ${fit.seed ?? i}`;
    const mark = fit.is_threshold ? "" : " ⚠";
    seedTabs.append(
      h("button", { onclick: () => show(i), testid: `seed-tab-${fit.seed ?? i}` }, name + mark),
    );
  });

  const element = h(
    "div",
    { testid: "model-page", "data-model-id": model.id },
    h(
      "section",
      { class: "panel" },
      h("h2", {}, `Model ${model.id}`),
      h(
        "dl",
        { class: "facts" },
        ...fact("θ (mean over seeds)", theta(model.theta, model.theta_is_infinite), "model-theta"),
        ...fact("R̂ (predicted average reward)", num(model.r_hat, 3), "model-r-hat"),
        ...fact("α", String(model.alpha)),
        ...fact("N_s", String(model.n_states), "model-n-states"),
        ...fact("method", model.method),
        // An experiment's model learned from the experiment's own exploration (its provenance).
        ...fact("runs", model.run_ids.join(", ") || "— (an experiment's exploration)"),
        ...fact("rigs", model.rigs.join(", "), "model-rigs"),
        ...fact("seeds", model.seeds.join(", ")),
        ...fact("transitions used", String(model.transitions_used)),
        ...fact("fitted", date(model.created_at)),
      ),
      model.theta_is_infinite
        ? h("p", { class: "muted" }, "θ = ∞: the optimal policy applies a1 in every state.")
        : null,
      model.theta === null && !model.theta_is_infinite
        ? h(
            "p",
            { class: "warning", testid: "no-threshold" },
            "No single θ: the policy of at least one seed is not a threshold (see the seeds below).",
          )
        : null,
    ),
    h(
      "section",
      { class: "panel" },
      h("div", { class: "panel-head" }, h("h2", {}, "Per seed"), seedTabs),
      seedBox,
    ),
    provenancePanel("model", model.provenance),
  );
  if (model.per_seed.length) show(0);
  return element;
}

function fact(label: string, value: string, testid?: string): HTMLElement[] {
  return [h("dt", {}, label), h("dd", { testid }, value)];
}

function seedSection(fit: SeedFit): HTMLElement {
  const n = fit.centers.length;
  const order = [...Array(n).keys()].sort((a, b) => fit.centers[a][0] - fit.centers[b][0]);
  const labels = order.map(String);
  const countOut = (a: number, s: number) => fit.counts[a][s].reduce((x, y) => x + y, 0);
  let lowPairs = 0;

  const rows = order.map((s) => {
    const countCells = ACTIONS.map((_, a) => {
      const count = countOut(a, s);
      const low = count < LOW_COUNT;
      if (low) lowPairs++;
      return h(
        "span",
        {
          class: low ? "count low" : "count",
          title: low ? `fewer than ${LOW_COUNT} transitions: P and R are unreliable` : "",
        },
        low ? `⚠ ${count}` : String(count),
      );
    });
    const rewardCells = ACTIONS.map((_, a) =>
      fit.available[s][a] ? num(fit.R[s][a]) : h("span", { class: "muted" }, "n/a"),
    );
    const action = fit.policy[s] === 1 ? "a1" : "a0";
    return [
      h(
        "span",
        {},
        String(s),
        s === fit.initial_state
          ? h("span", { class: "badge", title: "initial state (ball at rest)" }, "start")
          : null,
      ),
      num(fit.centers[s][0]),
      ...countCells,
      ...rewardCells,
      h("span", { class: `action ${action}` }, action),
      num(fit.bias[s], 3),
    ];
  });

  const states = table(
    ["state", "centre H̄ (px)", "n(a0)", "n(a1)", "R(s, a0)", "R(s, a1)", "π(s)", "bias V(s)"],
    rows,
    { class: "states", testid: "model-states", "data-n-states": n },
  );
  return h(
    "div",
    { testid: "seed-fit" },
    h(
      "dl",
      { class: "facts" },
      ...fact("θ (this seed)", seedTheta(fit)),
      ...fact("threshold policy", fit.is_threshold ? "yes" : "no"),
      ...fact("gain (R̂ of this seed)", num(fit.gain, 3)),
      ...fact(
        "policy, by rising centre",
        order.map((s) => (fit.policy[s] === 1 ? "a1" : "a0")).join(" "),
        "model-policy",
      ),
    ),
    lowPairs
      ? h(
          "p",
          { class: "warning", testid: "low-count-warning" },
          `⚠ ${lowPairs} (state, action) ${lowPairs === 1 ? "pair has" : "pairs have"} fewer than ` +
            `${LOW_COUNT} transitions: their P and R rest on little data.`,
        )
      : null,
    h("div", { class: "table-scroll" }, states),
    h(
      "div",
      { class: "heatmaps" },
      ...ACTIONS.map((name, a) =>
        heatmap(
          order.map((s) => order.map((t) => fit.P[a][s][t])),
          order.map((s) => order.map((t) => fit.counts[a][s][t])),
          labels,
          `P(s′ | s, ${name})`,
        ),
      ),
    ),
  );
}
