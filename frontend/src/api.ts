/**
 * Gyre's REST API through openapi-fetch, typed by the generated api-schema.d.ts: a path, parameter or body
 * the server does not publish fails the typecheck. A refused request throws ApiError with the `detail`.
 * The session cookie goes with every call; each state change also carries the session's CSRF token, and
 * a 401 from any call but the sign-in's own tells the listeners of `onSignedOut`.
 */
import createClient from "openapi-fetch";
import type { paths } from "./api-schema";
import type {
  EvaluationRequest,
  ExplorationRequest,
  FitRequest,
  PolicyRequest,
  RegionsQuery,
  VisionThresholds,
} from "./types";

export class ApiError extends Error {
  constructor(
    readonly status: number,
    message: string,
    /** The request fields (of the body or query) a 422 names, each with its message. */
    readonly fields: ReadonlyMap<string, string> = new Map(),
  ) {
    super(message);
    this.name = "ApiError";
  }
}

interface ValidationItem {
  loc?: (string | number)[];
  msg?: string;
}

/** The fields a FastAPI validation `detail` names ("body"/"query" and the field), each with its message. */
export function detailFields(detail: unknown): Map<string, string> {
  const fields = new Map<string, string>();
  if (!Array.isArray(detail)) return fields;
  for (const item of detail as ValidationItem[]) {
    const [where, name] = item.loc ?? [];
    if ((where === "body" || where === "query") && name !== undefined) {
      const previous = fields.get(String(name));
      const message = item.msg ?? "";
      fields.set(String(name), previous ? `${previous}; ${message}` : message);
    }
  }
  return fields;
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

// Typed for the JSON answers (a CSV or dataset download is fetched apart from the client).
const client = createClient<paths, "application/json">({ headers: { Accept: "application/json" } });
export type ApiClient = typeof client;

const SESSION_PATH = "/api/session";
const CSRF_HEADER = "X-CSRF-Token";
const SAFE_METHODS = new Set(["GET", "HEAD", "OPTIONS"]);
let csrfToken: string | null = null;
const signedOutListeners = new Set<(message: string) => void>();

/** The session's CSRF token (from POST or GET /api/session), sent with every state change. */
export function useCsrfToken(token: string | null): void {
  csrfToken = token;
}

/** Calls `listener` with the server's message whenever a call is refused for want of credentials. */
export function onSignedOut(listener: (message: string) => void): () => void {
  signedOutListeners.add(listener);
  return () => signedOutListeners.delete(listener);
}

client.use({
  onRequest({ request }) {
    if (csrfToken !== null && !SAFE_METHODS.has(request.method)) request.headers.set(CSRF_HEADER, csrfToken);
    return request;
  },
  async onResponse({ request, response }) {
    if (response.status === 401 && new URL(request.url).pathname !== SESSION_PATH) {
      const payload = (await response
        .clone()
        .json()
        .catch(() => ({}))) as { detail?: unknown };
      const message = payload.detail !== undefined ? detailText(payload.detail) : "signed out";
      for (const listener of signedOutListeners) listener(message);
    }
    return response;
  },
});

interface Answer<T> {
  data?: T;
  error?: unknown;
  response: Response;
}

/** The answer's body, or ApiError with the server's message (status 0: the server did not answer). */
async function unwrap<T>(what: string, pending: Promise<Answer<T>>): Promise<T> {
  let answer: Answer<T>;
  try {
    answer = await pending;
  } catch (err) {
    throw new ApiError(0, `server unreachable (${what}): ${String(err)}`);
  }
  const { data, error, response } = answer;
  if (!response.ok) {
    const detail = (error as { detail?: unknown } | undefined)?.detail;
    const message = detail !== undefined ? detailText(detail) : `${response.status} ${response.statusText}`;
    throw new ApiError(response.status, message, detailFields(detail));
  }
  return data as T;
}

/** Which page of a list: at most `limit` items (the server's default without it) after `offset`. */
export interface PageQuery {
  limit?: number;
  offset?: number;
}

/** A page of a list that one rig's items can be picked from (`rig`: only that rig's). */
export interface RigPageQuery extends PageQuery {
  rig?: string;
}

interface Paged<T> {
  items: T[];
  total: number;
}

/**
 * Every item of a paged list, page after page of the server's default size (for lists the UI needs whole:
 * a run's transitions to plot, the policies). A list that grows meanwhile may repeat an item.
 */
export async function allPages<T>(fetchPage: (query: PageQuery) => Promise<Paged<T>>): Promise<T[]> {
  const items: T[] = [];
  for (;;) {
    const page = await fetchPage({ offset: items.length });
    items.push(...page.items);
    if (page.items.length === 0 || items.length >= page.total) return items;
  }
}

const runPath = (id: number) => ({ params: { path: { run_id: id } } });

export const api = {
  session: () => unwrap("GET /api/session", client.GET("/api/session")),
  signIn: (token: string) => unwrap("POST /api/session", client.POST("/api/session", { body: { token } })),
  signOut: () => unwrap("DELETE /api/session", client.DELETE("/api/session")),

  rig: () => unwrap("GET /api/rig", client.GET("/api/rig")),
  estop: () => unwrap("POST /api/rig/estop", client.POST("/api/rig/estop")),
  reset: () => unwrap("POST /api/rig/reset", client.POST("/api/rig/reset")),
  stop: () => unwrap("POST /api/rig/stop", client.POST("/api/rig/stop")),
  rigs: () => unwrap("GET /api/rigs", client.GET("/api/rigs")),

  runs: (query: RigPageQuery = {}) => unwrap("GET /api/runs", client.GET("/api/runs", { params: { query } })),
  run: (id: number) => unwrap(`GET /api/runs/${id}`, client.GET("/api/runs/{run_id}", runPath(id))),
  deleteRun: (id: number) =>
    unwrap(`DELETE /api/runs/${id}`, client.DELETE("/api/runs/{run_id}", runPath(id))),
  transitions: (id: number, query: PageQuery = {}) =>
    unwrap(
      `GET /api/runs/${id}/transitions`,
      client.GET("/api/runs/{run_id}/transitions", { params: { path: { run_id: id }, query } }),
    ),
  transitionsCsvUrl: (id: number) => `/api/runs/${id}/transitions?format=csv`,
  /** The runs as a dataset (a zip of Parquet tables and a manifest), for `gyre import`. */
  datasetUrl: (ids: number[]) => `/api/datasets?run_ids=${ids.join(",")}`,
  startExploration: (body: ExplorationRequest) =>
    unwrap("POST /api/runs/exploration", client.POST("/api/runs/exploration", { body })),
  startEvaluation: (body: EvaluationRequest) =>
    unwrap("POST /api/runs/evaluation", client.POST("/api/runs/evaluation", { body })),
  startControl: (policyId: number) =>
    unwrap("POST /api/runs/control", client.POST("/api/runs/control", { body: { policy_id: policyId } })),

  models: (query: RigPageQuery = {}) =>
    unwrap("GET /api/models", client.GET("/api/models", { params: { query } })),
  model: (id: number) =>
    unwrap(
      `GET /api/models/${id}`,
      client.GET("/api/models/{model_id}", { params: { path: { model_id: id } } }),
    ),
  startFit: (body: FitRequest) => unwrap("POST /api/models/jobs", client.POST("/api/models/jobs", { body })),
  fitJob: (id: number) =>
    unwrap(
      `GET /api/models/jobs/${id}`,
      client.GET("/api/models/jobs/{job_id}", { params: { path: { job_id: id } } }),
    ),
  regions: (id: number, query: RegionsQuery) =>
    unwrap(
      `GET /api/models/${id}/regions`,
      client.GET("/api/models/{model_id}/regions", { params: { path: { model_id: id }, query } }),
    ),

  policies: (query: PageQuery = {}) =>
    unwrap("GET /api/policies", client.GET("/api/policies", { params: { query } })),
  createPolicy: (body: PolicyRequest) => unwrap("POST /api/policies", client.POST("/api/policies", { body })),
  activatePolicy: (id: number) =>
    unwrap(
      `POST /api/policies/${id}/activate`,
      client.POST("/api/policies/{policy_id}/activate", { params: { path: { policy_id: id } } }),
    ),

  cameraUrl: () => `/api/camera.jpg?t=${Date.now()}`,

  thresholds: () => unwrap("GET /api/vision/thresholds", client.GET("/api/vision/thresholds")),
  saveThresholds: (body: VisionThresholds) =>
    unwrap("PUT /api/vision/thresholds", client.PUT("/api/vision/thresholds", { body })),
  maskUrl: () => `/api/vision/mask.png?t=${Date.now()}`,
};
