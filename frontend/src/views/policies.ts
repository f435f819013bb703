/**
 * Policies view: the policies with the active one marked, create / activate, evaluations with progress,
 * Figure 3. Every rig's policies are listed; only this server's rig's can be activated, evaluated or run.
 */
import { allPages } from "../api";
import { PerformancePlot, type PolicyPerformance } from "../charts/performance";
import type { View } from "../context";
import { h, tableOr } from "../dom";
import { date, num, params, revolutions } from "../format";
import { ProgressBar } from "../progress";
import type { Model, Policy, Run } from "../types";
import { createPolicyForm, evaluationForm } from "./policy-forms";

const RENDER_MS = 300;

export const policiesView: View = (root, ctx) => {
  const createForm = createPolicyForm();
  const evalForm = evaluationForm();
  const createButton = h(
    "button",
    { class: "primary", testid: "create-policy", "data-operator": true },
    "Create policy",
  );
  const evalButton = h(
    "button",
    { class: "primary", testid: "start-evaluation", "data-operator": true },
    "Run evaluation",
  );
  const controlButton = h(
    "button",
    { testid: "start-control", "data-operator": true },
    "Run control (until stopped)",
  );
  const progress = new ProgressBar("eval-progress");
  const controlStatus = h(
    "p",
    { class: "muted small", testid: "control-status" },
    "Activating a policy while control runs switches the rig to it at the next revolution.",
  );
  const policyList = h("div", { class: "table-wrap", testid: "policies-table" });
  const evalList = h("div", { class: "table-wrap", testid: "evaluations-table" });
  const plotBox = h("div", { class: "chart", testid: "fig3-plot", "data-policies": 0 });

  root.append(
    h("section", { class: "panel" }, h("h2", {}, "Policies"), policyList),
    h(
      "div",
      { class: "two-col" },
      h("section", { class: "panel" }, h("h2", {}, "Create"), createForm.element, createButton),
      h(
        "section",
        { class: "panel" },
        h("h2", {}, "Evaluate"),
        evalForm.element,
        h("div", { class: "row buttons" }, evalButton, controlButton),
        progress.element,
        controlStatus,
      ),
    ),
    h(
      "section",
      { class: "panel" },
      h("h2", {}, "Performance against cost (Figure 3): R̄ = H̄ − αC̄"),
      plotBox,
      h(
        "p",
        { class: "muted small" },
        "Each line is one policy's measured H̄ and C̄ over its evaluations, extended over α; " +
          "dots are the R̄ measured at the α each evaluation was run with.",
      ),
    ),
    h("section", { class: "panel" }, h("h2", {}, "Evaluations"), evalList),
  );
  const plot = new PerformancePlot(plotBox);

  let policies: Policy[] = [];
  let ownRig: string | undefined;
  let models: Model[] = [];
  const evaluations = new Map<number, Run>();
  let trackedRun: number | null = null;
  let renderPending = false;

  const renderPolicies = () => {
    policyList.replaceChildren(
      tableOr(
        "no policies yet",
        ["policy", "rig", "label", "kind", "parameters", "model", "created", "active", ""],
        policies.map((p) => [
          String(p.id),
          h("span", { class: p.rig === ownRig ? "rig own" : "rig" }, p.rig),
          p.label,
          p.kind,
          params(p.params),
          p.model_id === null ? "—" : h("a", { href: `#/models/${p.model_id}` }, `model ${p.model_id}`),
          date(p.created_at),
          p.active ? h("span", { class: "badge active", testid: `policy-active-${p.id}` }, "● active") : "",
          p.active ? "" : activateButton(p),
        ]),
        { class: "policies" },
      ),
    );
    evalForm.setPolicies(policies, models, ownRig);
  };

  // Another rig's policy is shown but greyed out: only its own server may activate it (the API says 409).
  const activateButton = (p: Policy) =>
    p.rig === ownRig
      ? h(
          "button",
          { testid: `activate-${p.id}`, "data-operator": true, onclick: () => void activate(p.id) },
          "Activate",
        )
      : h(
          "button",
          {
            testid: `activate-${p.id}`,
            disabled: true,
            title: `a policy of rig ${p.rig}: only its own server activates it (this one drives ${ownRig})`,
          },
          "Activate",
        );

  const renderEvaluations = () => {
    renderPending = false;
    const runs = [...evaluations.values()].sort((a, b) => b.id - a.id);
    const label = (id: number | null) => policies.find((p) => p.id === id)?.label ?? `policy ${id}`;
    evalList.replaceChildren(
      tableOr(
        "no evaluations yet",
        ["run", "policy", "α", "revolutions", "H̄", "C̄", "R̄", "status", "started"],
        runs.map((r) => [
          String(r.id),
          label(r.policy_id),
          num(r.alpha),
          revolutions(r.revolutions_done, r.revolutions_planned),
          num(r.h_bar),
          num(r.c_bar),
          num(r.r_bar),
          h("span", { class: `status ${r.status}` }, r.status),
          date(r.started_at),
        ]),
      ),
    );
    plot.set(performanceOf(runs, label));
    const tracked = trackedRun === null ? undefined : evaluations.get(trackedRun);
    if (tracked)
      progress.set(
        tracked.revolutions_done,
        tracked.revolutions_planned,
        `run ${tracked.id} ${tracked.status}`,
      );
  };
  const scheduleRender = () => {
    if (renderPending) return;
    renderPending = true;
    window.setTimeout(renderEvaluations, RENDER_MS);
  };

  async function load(): Promise<void> {
    // Every policy, model (any may become a policy) and run (for the evaluations among them).
    const result = await ctx.errors.guard("Load policies", () =>
      Promise.all([
        allPages(ctx.api.policies),
        allPages(ctx.api.models),
        allPages(ctx.api.runs),
        ctx.api.rig(),
      ]),
    );
    if (!result) return;
    [policies, models, ownRig] = [result[0], result[1], result[3].rig_name];
    const runs = result[2].sort((a, b) => b.id - a.id);
    for (const run of runs) if (run.kind === "evaluation") evaluations.set(run.id, run);
    const newest = runs.find((run) => run.kind === "evaluation");
    if (newest && trackedRun === null) trackedRun = newest.id;
    createForm.setModels(models);
    renderPolicies();
    renderEvaluations();
  }

  function showControl(run: Run): void {
    const policy = String(run.params.policy);
    controlStatus.textContent =
      run.status === "running"
        ? `Control run ${run.id} with ${policy}: ${run.revolutions_done} revolutions`
        : `Control run ${run.id} with ${policy} ${run.status}${run.reason ? ` (${run.reason})` : ""}`;
  }

  async function activate(id: number): Promise<void> {
    const policy = await ctx.errors.guard(`Activate policy ${id}`, () => ctx.api.activatePolicy(id));
    if (policy) await load();
  }

  createButton.addEventListener("click", async () => {
    const policy = await ctx.errors.guard("Create policy", () => ctx.api.createPolicy(createForm.request()));
    if (policy) await load();
  });
  evalButton.addEventListener("click", async () => {
    const run = await ctx.errors.guard("Run evaluation", () => ctx.api.startEvaluation(evalForm.values()));
    if (!run) return;
    trackedRun = run.id;
    evaluations.set(run.id, run);
    renderEvaluations();
  });
  controlButton.addEventListener("click", async () => {
    const run = await ctx.errors.guard("Run control", () =>
      ctx.api.startControl(evalForm.values().policy_id),
    );
    if (run)
      progress.set(
        run.revolutions_done,
        null,
        `control run ${run.id} (Stop run on Live ends it; e-stop, above, stops the arm)`,
      );
  });

  const unsubscribe = ctx.rig.onRun((run) => {
    if (run.kind === "control") showControl(run);
    if (run.kind !== "evaluation") return;
    evaluations.set(run.id, run);
    scheduleRender();
  });
  const poll = window.setInterval(async () => {
    if (trackedRun === null || evaluations.get(trackedRun)?.status !== "running") return;
    const run = await ctx.api.run(trackedRun).catch(() => null);
    if (run) {
      evaluations.set(run.id, run);
      scheduleRender();
    }
  }, 1000);

  void load();
  return () => {
    unsubscribe();
    window.clearInterval(poll);
    plot.destroy();
  };
};

/** Each policy's H̄ and C̄ pooled over its evaluations (weighted by revolutions), and the R̄ of each. */
function performanceOf(runs: Run[], label: (id: number | null) => string): PolicyPerformance[] {
  const byPolicy = new Map<number, Run[]>();
  for (const run of runs) {
    if (run.policy_id === null || run.h_bar === null || run.c_bar === null || run.status === "failed")
      continue;
    byPolicy.set(run.policy_id, [...(byPolicy.get(run.policy_id) ?? []), run]);
  }
  return [...byPolicy.entries()]
    .sort(([a], [b]) => a - b)
    .map(([policyId, policyRuns]) => {
      const weight = (r: Run) => Math.max(1, r.revolutions_done);
      const total = policyRuns.reduce((n, r) => n + weight(r), 0);
      return {
        label: label(policyId),
        h_bar: policyRuns.reduce((s, r) => s + weight(r) * (r.h_bar ?? 0), 0) / total,
        c_bar: policyRuns.reduce((s, r) => s + weight(r) * (r.c_bar ?? 0), 0) / total,
        measured: policyRuns
          .filter((r) => r.alpha !== null && r.r_bar !== null)
          .map((r) => ({ alpha: r.alpha as number, r_bar: r.r_bar as number })),
      };
    });
}
