/**
 * The forms of the Policies view: create a policy (from a model, a threshold, a constant action) and run
 * one.
 */
import { field, h, numberInput, replace, select } from "../dom";
import { theta } from "../format";
import type { Model, Policy, PolicyRequest } from "../types";

type Kind = PolicyRequest["kind"];

export function createPolicyForm(): {
  element: HTMLElement;
  request: () => PolicyRequest;
  setModels: (models: Model[]) => void;
} {
  const kind = select("policy_kind", [
    ["model", "from a model"],
    ["threshold", "threshold θ: a1 below, a0 above"],
    ["constant", "constant action"],
  ]);
  const model = h("select", { name: "model_id", testid: "select-policy-model" });
  const thetaInput = numberInput("theta", 27, { step: "any" });
  const action = select("action", [
    ["a1", "a1 (always drive)"],
    ["a0", "a0 (never drive)"],
  ]);
  const fieldsFor: Record<Kind, HTMLElement> = {
    model: field("model", model),
    threshold: field("θ (px)", thetaInput),
    constant: field("action", action),
  };
  const box = h("div", { class: "row" });
  const showFields = () => replace(box, fieldsFor[kind.value as Kind]);
  kind.addEventListener("change", showFields);
  showFields();

  return {
    element: h("div", { class: "row", "data-operator": true }, field("kind", kind), box),
    request: () => {
      switch (kind.value as Kind) {
        case "model":
          return { kind: "model", model_id: Number(model.value) };
        case "threshold":
          return { kind: "threshold", theta: thetaInput.valueAsNumber };
        case "constant":
          return { kind: "constant", action: action.value as "a0" | "a1" };
      }
    },
    setModels: (models) => {
      const previous = model.value;
      replace(
        model,
        ...models.map((m) =>
          h(
            "option",
            { value: m.id },
            `model ${m.id}: α ${m.alpha}, θ ${theta(m.theta, m.theta_is_infinite)}`,
          ),
        ),
      );
      if (models.some((m) => String(m.id) === previous)) model.value = previous;
    },
  };
}

export function evaluationForm(): {
  element: HTMLElement;
  values: () => { policy_id: number; revolutions: number; alpha: number };
  /** Another rig's policies are listed but disabled: only this server's rig (`ownRig`) can run them. */
  setPolicies: (policies: Policy[], models: Model[], ownRig: string | undefined) => void;
} {
  const policy = h("select", { name: "policy_id", testid: "select-eval-policy" });
  const revolutions = numberInput("eval_revolutions", 1000, { min: 1 });
  const alpha = numberInput("eval_alpha", 1, { min: 0, step: "any" });
  let modelAlpha = new Map<string, number>();
  policy.addEventListener("change", () => {
    const a = modelAlpha.get(policy.value);
    if (a !== undefined) alpha.value = String(a);
  });
  return {
    element: h(
      "div",
      { class: "row", "data-operator": true },
      field("policy", policy),
      field("revolutions", revolutions),
      field("α", alpha),
    ),
    values: () => ({
      policy_id: Number(policy.value),
      revolutions: revolutions.valueAsNumber,
      alpha: alpha.valueAsNumber,
    }),
    setPolicies: (all, models, ownRig) => {
      const previous = policy.value;
      const policies = all.filter((p) => p.rig === ownRig);
      modelAlpha = new Map(
        policies.flatMap((p) => {
          const m = models.find((model) => model.id === p.model_id);
          return m ? [[String(p.id), m.alpha] as [string, number]] : [];
        }),
      );
      replace(
        policy,
        ...all.map((p) =>
          p.rig === ownRig
            ? h("option", { value: p.id }, `${p.id}: ${p.label}${p.active ? " (active)" : ""}`)
            : h("option", { value: p.id, disabled: true }, `${p.id}: ${p.label} (rig ${p.rig})`),
        ),
      );
      const active = policies.find((p) => p.active);
      const keep = policies.some((p) => String(p.id) === previous);
      policy.value = keep ? previous : active ? String(active.id) : policies[0] ? String(policies[0].id) : "";
      if (!keep) policy.dispatchEvent(new Event("change"));
    },
  };
}
