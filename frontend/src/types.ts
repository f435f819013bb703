/** Shapes of the Gyre HTTP API and the live WebSocket messages (docs/api.md). */

export type Mode = "idle" | "exploration" | "control" | "evaluation" | "estop";
export type ActionName = "a0" | "a1";

export interface Run {
  id: number;
  kind: "exploration" | "evaluation" | "control";
  status: "running" | "completed" | "aborted" | "failed";
  schedule: string | null;
  params: Record<string, unknown>;
  policy_id: number | null;
  alpha: number | null;
  started_at: string;
  ended_at: string | null;
  revolutions_done: number;
  revolutions_planned: number | null;
  /** Why the run aborted or failed, when it did. */
  reason?: string | null;
  h_bar: number | null;
  c_bar: number | null;
  r_bar: number | null;
}

export interface LoopStats {
  ticks: number;
  overruns: number;
  detection_failures: number;
  clamped_targets: number;
  tick_p50_ms: number;
  tick_p99_ms: number;
  lateness_ms: number;
  section_p99_ms: Record<string, number>;
  /** Rows waiting to be written, and writes that failed, in the run recorder. */
  recorder_backlog?: number;
  recorder_failures?: number;
}

export interface Detection {
  ball: [number, number] | null;
  patch: [number, number] | null;
  h: number | null;
  ok: boolean;
  reason: string | null;
}

export interface Rig {
  mode: Mode;
  run_id: number | null;
  run: Run | null;
  active_policy_id: number | null;
  estop_reason: string | null;
  faults: string[];
  stats: LoopStats;
  last_detection: Detection | null;
  rig: string;
  sim_speed: number;
}

/** The vision thresholds the loop classifies pixels with (app/vision/thresholds.py); all integers. */
export interface VisionThresholds {
  /** A pixel is bright when max(R, G) ≥ this. */
  min_brightness: number;
  /** A bright pixel is ball when G − R ≥ this … */
  ball_margin: number;
  /** … and B ≤ this. */
  max_ball_blue: number;
  /** A bright pixel is patch when R − G ≥ this. */
  patch_margin: number;
  /** Blobs smaller than this many pixels are ignored as noise. */
  min_blob_px: number;
}

export interface Transition {
  index: number;
  start_h_bar: number | null;
  action: ActionName;
  h_bar: number | null;
  cost: number;
  valid: boolean;
  start_features: (number | null)[];
  features: (number | null)[];
}

export interface SeedFit {
  seed: number | null;
  centers: number[][];
  /** (action, state, state) */
  counts: number[][][];
  /** (action, state, state) */
  P: number[][][];
  /** (state, action) */
  R: (number | null)[][];
  /** (state, action) */
  available: boolean[][];
  policy: number[];
  gain: number | null;
  bias: (number | null)[];
  theta: number | null;
  is_threshold: boolean;
  initial_state: number;
}

export interface Model {
  id: number;
  created_at: string;
  run_ids: number[];
  alpha: number;
  n_states: number;
  method: "kmeans" | "uniform";
  seeds: number[];
  theta: number | null;
  theta_is_infinite: boolean;
  r_hat: number | null;
  transitions_used: number;
  per_seed: SeedFit[];
}

export interface Policy {
  id: number;
  kind: "model" | "threshold" | "constant";
  params: Record<string, unknown>;
  model_id: number | null;
  active: boolean;
  created_at: string;
  label: string;
}

export type ExplorationRequest =
  | { schedule: "paper"; runs: number; k_min: number; k_max: number }
  | { schedule: "random"; revolutions: number; p_a1: number; seed: number }
  | { schedule: "plan"; plan: string };

export interface FitRequest {
  run_ids: number[];
  alpha: number;
  n_states: number;
  method: "kmeans" | "uniform";
  seeds: number[];
}

export type PolicyRequest =
  | { kind: "model"; model_id: number }
  | { kind: "threshold"; theta: number }
  | { kind: "constant"; action: ActionName };

export interface FrameMessage {
  type: "frame";
  t: number;
  index: number;
  h: number | null;
  ok: boolean;
  action: ActionName | null;
  targets: [number, number];
  mode: Mode;
  run_id: number | null;
}

export interface RevolutionMessage {
  type: "revolution";
  run_id: number | null;
  index: number;
  h_bar: number | null;
  action: ActionName | null;
  state: number | null;
  valid: boolean;
}

export interface RunMessage {
  type: "run";
  run: Run;
}

export type LiveMessage = FrameMessage | RevolutionMessage | RunMessage;
