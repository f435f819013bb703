/** Typed client of Gyre's REST API; a refused request throws ApiError with the server's `detail`. */
import type {
  ExplorationRequest,
  FitRequest,
  Model,
  Policy,
  PolicyRequest,
  Rig,
  Run,
  Transition,
  VisionThresholds,
} from "./types";

export class ApiError extends Error {
  constructor(
    readonly status: number,
    message: string,
  ) {
    super(message);
    this.name = "ApiError";
  }
}

interface ValidationItem {
  loc?: (string | number)[];
  msg?: string;
}

/** The server's `detail` as one line of text (FastAPI validation lists joined as "loc: msg"). */
export function detailText(detail: unknown): string {
  if (typeof detail === "string") return detail;
  if (Array.isArray(detail)) {
    return detail
      .map((item: ValidationItem) => {
        const loc = (item.loc ?? []).filter((part) => part !== "body").join(".");
        return loc ? `${loc}: ${item.msg ?? ""}` : (item.msg ?? JSON.stringify(item));
      })
      .join("; ");
  }
  return JSON.stringify(detail);
}

async function request<T>(method: string, path: string, body?: unknown): Promise<T> {
  const init: RequestInit = { method, headers: { Accept: "application/json" } };
  if (body !== undefined) {
    init.headers = { ...init.headers, "Content-Type": "application/json" };
    init.body = JSON.stringify(body);
  }
  let response: Response;
  try {
    response = await fetch(path, init);
  } catch (err) {
    throw new ApiError(0, `server unreachable (${method} ${path}): ${String(err)}`);
  }
  if (!response.ok) {
    let message = `${response.status} ${response.statusText}`;
    try {
      const payload = (await response.json()) as { detail?: unknown };
      if (payload.detail !== undefined) message = detailText(payload.detail);
    } catch {
      // The body was not JSON: keep the status line as the message.
    }
    throw new ApiError(response.status, message);
  }
  return (await response.json()) as T;
}

export const api = {
  rig: () => request<Rig>("GET", "/api/rig"),
  estop: () => request<Rig>("POST", "/api/rig/estop"),
  reset: () => request<Rig>("POST", "/api/rig/reset"),
  stop: () => request<Rig>("POST", "/api/rig/stop"),

  runs: () => request<Run[]>("GET", "/api/runs"),
  run: (id: number) => request<Run>("GET", `/api/runs/${id}`),
  transitions: (id: number) => request<Transition[]>("GET", `/api/runs/${id}/transitions`),
  transitionsCsvUrl: (id: number) => `/api/runs/${id}/transitions?format=csv`,
  startExploration: (body: ExplorationRequest) => request<Run>("POST", "/api/runs/exploration", body),
  startEvaluation: (body: { policy_id: number; revolutions: number; alpha: number }) =>
    request<Run>("POST", "/api/runs/evaluation", body),
  startControl: (policyId: number) => request<Run>("POST", "/api/runs/control", { policy_id: policyId }),

  models: () => request<Model[]>("GET", "/api/models"),
  model: (id: number) => request<Model>("GET", `/api/models/${id}`),
  fitModel: (body: FitRequest) => request<Model>("POST", "/api/models", body),

  policies: () => request<Policy[]>("GET", "/api/policies"),
  createPolicy: (body: PolicyRequest) => request<Policy>("POST", "/api/policies", body),
  activatePolicy: (id: number) => request<Policy>("POST", `/api/policies/${id}/activate`),

  cameraUrl: () => `/api/camera.jpg?t=${Date.now()}`,

  thresholds: () => request<VisionThresholds>("GET", "/api/vision/thresholds"),
  saveThresholds: (body: VisionThresholds) =>
    request<VisionThresholds>("PUT", "/api/vision/thresholds", body),
  maskUrl: () => `/api/vision/mask.png?t=${Date.now()}`,
};
