/**
 * What produced a run or a model (its stored `provenance`): the key items as a definition list, and the
 * whole snapshot as JSON in a collapsible block, so a result can be traced to its rig, settings and code.
 */
import { h } from "../dom";

type Snapshot = Record<string, unknown>;
type Fact = [label: string, value: string, testid: string];

/** The snapshot's value at `path`, if it is there. */
function at(snapshot: Snapshot, ...path: string[]): unknown {
  let value: unknown = snapshot;
  for (const key of path) {
    if (value === null || typeof value !== "object") return undefined;
    value = (value as Snapshot)[key];
  }
  return value;
}

function text(value: unknown): string {
  if (value === null || value === undefined) return "—";
  return typeof value === "object" ? JSON.stringify(value) : String(value);
}

/** Gyre's version and commit (with a mark for uncommitted changes), as both snapshots record them. */
function codeFacts(snapshot: Snapshot): Fact[] {
  const commit = at(snapshot, "gyre", "commit");
  const dirty = at(snapshot, "gyre", "dirty") === true ? " (with uncommitted changes)" : "";
  return [
    ["Gyre version", text(at(snapshot, "gyre", "version")), "provenance-version"],
    [
      "git commit",
      typeof commit === "string" ? `${commit}${dirty}` : "— (not run from a checkout)",
      "provenance-commit",
    ],
  ];
}

function runFacts(snapshot: Snapshot): Fact[] {
  const actions = at(snapshot, "actions");
  const period = at(snapshot, "loop_period_s");
  const facts: Fact[] = [
    ["rig", text(at(snapshot, "rig_name")), "provenance-rig"],
    ["rig file", text(at(snapshot, "rig_file", "kind")), "provenance-rig-kind"],
    ["loop period", typeof period === "number" ? `${period * 1000} ms` : "—", "provenance-period"],
    [
      "actions",
      actions && typeof actions === "object" ? Object.keys(actions).join(", ") : "—",
      "provenance-actions",
    ],
  ];
  if (at(snapshot, "sim") !== undefined)
    facts.push(["simulator seed", text(at(snapshot, "sim", "seed")), "provenance-sim-seed"]);
  return [...facts, ...codeFacts(snapshot)];
}

function modelFacts(snapshot: Snapshot): Fact[] {
  const runIds = at(snapshot, "inputs", "run_ids");
  const experiment = at(snapshot, "experiment", "id");
  // An experiment's model learned from the experiment's own exploration, not from stored runs.
  const facts: Fact[] =
    experiment === undefined
      ? []
      : [
          [
            "experiment",
            `experiment ${text(experiment)} (seed ${text(at(snapshot, "experiment", "seed"))})`,
            "provenance-experiment",
          ],
        ];
  return [
    ...facts,
    ["runs", Array.isArray(runIds) && runIds.length ? runIds.join(", ") : "—", "provenance-runs"],
    ["transitions", text(at(snapshot, "transitions", "count")), "provenance-transitions"],
    ["transitions SHA-256", text(at(snapshot, "transitions", "sha256")), "provenance-sha256"],
    ...codeFacts(snapshot),
  ];
}

/** The provenance panel of a run or a model; a note instead for one recorded before provenance. */
export function provenancePanel(kind: "run" | "model", snapshot: Snapshot | null | undefined): HTMLElement {
  const body: HTMLElement[] = snapshot
    ? [
        h(
          "dl",
          { class: "facts narrow" },
          ...(kind === "run" ? runFacts(snapshot) : modelFacts(snapshot)).flatMap(
            ([label, value, testid]) => [h("dt", {}, label), h("dd", { testid }, value)],
          ),
        ),
        h(
          "details",
          { testid: "provenance-details" },
          h(
            "summary",
            {},
            kind === "run" ? "the whole snapshot (rig file, thresholds, …)" : "the whole record",
          ),
          h("pre", { class: "json", testid: "provenance-json" }, JSON.stringify(snapshot, null, 2)),
        ),
      ]
    : [h("p", { class: "muted" }, `This ${kind} was recorded before Gyre stored provenance.`)];
  return h(
    "section",
    { class: "panel", testid: "provenance" },
    h(
      "h2",
      {},
      kind === "run" ? "Provenance: what produced this run" : "Provenance: the code and inputs of this fit",
    ),
    ...body,
  );
}
