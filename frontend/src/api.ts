/**
 * Gyre's REST API through openapi-fetch, typed by the generated api-schema.d.ts: a path, parameter or body
 * the server does not publish fails the typecheck. A refused request throws ApiError with the `detail`
 * and status; one that never reached the server throws ApiError with status 0; one whose view was left
 * throws Aborted. The session cookie goes with every call; each state change also carries the session's
 * CSRF token, read from its cookie, and a 401 from any call but the sign-in's own tells the listeners of
 * `onSignedOut`.
 */
import createClient from "openapi-fetch";
import type { paths } from "./api-schema";
import type {
  DatasetLayout,
  EvaluationRequest,
  ExperimentRequest,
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

  /** Whether the server never answered (a network error), rather than refusing. */
  get unreachable(): boolean {
    return this.status === 0;
  }
}

/** A call given up because the view that made it was left (its AbortSignal fired): nothing to show. */
export class Aborted extends Error {
  constructor(what: string) {
    super(`${what}: abandoned on leaving the view`);
    this.name = "Aborted";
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

const SESSION_PATH = "/api/session";
const CSRF_COOKIE = "gyre_csrf";
const CSRF_HEADER = "X-CSRF-Token";
const SAFE_METHODS = new Set(["GET", "HEAD", "OPTIONS"]);
const signedOutListeners = new Set<(message: string) => void>();

/**
 * The session's CSRF token, read from its cookie at each request (null when signed in by a token header,
 * or with --no-auth): a sign-in in another tab replaces the session and this cookie for every tab.
 */
export function csrfToken(): string | null {
  for (const pair of document.cookie.split(";")) {
    const [name, ...value] = pair.trim().split("=");
    if (name === CSRF_COOKIE) return decodeURIComponent(value.join("="));
  }
  return null;
}

function withCsrf(request: Request): Request {
  const token = csrfToken();
  if (token !== null) request.headers.set(CSRF_HEADER, token);
  return request;
}

/**
 * fetch, with the CSRF token on every state change and one retry on 403 with the token read afresh: a
 * session replaced while the request was on its way (another tab's sign-in) must not refuse an e-stop.
 */
async function sendWithCsrf(request: Request): Promise<Response> {
  if (SAFE_METHODS.has(request.method)) return fetch(request);
  const retry = request.clone();
  const response = await fetch(withCsrf(request));
  if (response.status !== 403 || csrfToken() === null) return response;
  return fetch(withCsrf(retry));
}

// Typed for the JSON answers (a CSV or dataset download is fetched apart from the client).
const client = createClient<paths, "application/json">({
  headers: { Accept: "application/json" },
  fetch: sendWithCsrf,
});
export type ApiClient = typeof client;

/** Calls `listener` with the server's message whenever a call is refused for want of credentials. */
export function onSignedOut(listener: (message: string) => void): () => void {
  signedOutListeners.add(listener);
  return () => signedOutListeners.delete(listener);
}

client.use({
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

/** The error for a request that got no answer: Aborted when `signal` fired, else unreachable (status 0). */
export function unanswered(what: string, err: unknown, signal?: AbortSignal): Error {
  if (signal?.aborted) return new Aborted(what);
  const reason = err instanceof Error ? err.message : String(err);
  return new ApiError(0, `the server could not be reached (${what}; network error: ${reason})`);
}

/** The answer's body, or ApiError with the server's message (status 0: the server did not answer). */
async function unwrap<T>(what: string, pending: Promise<Answer<T>>, signal?: AbortSignal): Promise<T> {
  let answer: Answer<T>;
  try {
    answer = await pending;
  } catch (err) {
    throw unanswered(what, err, signal);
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

/**
 * The API's calls, each given up when `signal` fires: a view makes its calls through the one its router
 * gives it, so that leaving the view aborts them (and none writes into the next view).
 */
export function apiWith(signal?: AbortSignal) {
  const call = <T>(what: string, pending: Promise<Answer<T>>) => unwrap(what, pending, signal);
  const runPath = (id: number) => ({ params: { path: { run_id: id } }, signal });
  const modelPath = (id: number) => ({ params: { path: { model_id: id } }, signal });
  return {
    signal,
    session: () => call("GET /api/session", client.GET("/api/session", { signal })),
    signIn: (token: string) =>
      call("POST /api/session", client.POST("/api/session", { body: { token }, signal })),
    signOut: () => call("DELETE /api/session", client.DELETE("/api/session", { signal })),

    rig: () => call("GET /api/rig", client.GET("/api/rig", { signal })),
    estop: () => call("POST /api/rig/estop", client.POST("/api/rig/estop", { signal })),
    reset: () => call("POST /api/rig/reset", client.POST("/api/rig/reset", { signal })),
    stop: () => call("POST /api/rig/stop", client.POST("/api/rig/stop", { signal })),
    rigs: () => call("GET /api/rigs", client.GET("/api/rigs", { signal })),

    runs: (query: RigPageQuery = {}) =>
      call("GET /api/runs", client.GET("/api/runs", { params: { query }, signal })),
    run: (id: number) => call(`GET /api/runs/${id}`, client.GET("/api/runs/{run_id}", runPath(id))),
    deleteRun: (id: number) =>
      call(`DELETE /api/runs/${id}`, client.DELETE("/api/runs/{run_id}", runPath(id))),
    transitions: (id: number, query: PageQuery = {}) =>
      call(
        `GET /api/runs/${id}/transitions`,
        client.GET("/api/runs/{run_id}/transitions", { params: { path: { run_id: id }, query }, signal }),
      ),
    frames: (id: number, query: PageQuery = {}) =>
      call(
        `GET /api/runs/${id}/frames`,
        client.GET("/api/runs/{run_id}/frames", { params: { path: { run_id: id }, query }, signal }),
      ),
    startExploration: (body: ExplorationRequest) =>
      call("POST /api/runs/exploration", client.POST("/api/runs/exploration", { body, signal })),
    startEvaluation: (body: EvaluationRequest) =>
      call("POST /api/runs/evaluation", client.POST("/api/runs/evaluation", { body, signal })),
    startControl: (policyId: number) =>
      call(
        "POST /api/runs/control",
        client.POST("/api/runs/control", { body: { policy_id: policyId }, signal }),
      ),

    models: (query: RigPageQuery = {}) =>
      call("GET /api/models", client.GET("/api/models", { params: { query }, signal })),
    model: (id: number) => call(`GET /api/models/${id}`, client.GET("/api/models/{model_id}", modelPath(id))),
    startFit: (body: FitRequest) =>
      call("POST /api/models/jobs", client.POST("/api/models/jobs", { body, signal })),
    fitJob: (id: number) =>
      call(
        `GET /api/models/jobs/${id}`,
        client.GET("/api/models/jobs/{job_id}", { params: { path: { job_id: id } }, signal }),
      ),
    regions: (id: number, query: RegionsQuery) =>
      call(
        `GET /api/models/${id}/regions`,
        client.GET("/api/models/{model_id}/regions", { params: { path: { model_id: id }, query }, signal }),
      ),

    policies: (query: PageQuery = {}) =>
      call("GET /api/policies", client.GET("/api/policies", { params: { query }, signal })),
    createPolicy: (body: PolicyRequest) =>
      call("POST /api/policies", client.POST("/api/policies", { body, signal })),
    activatePolicy: (id: number) =>
      call(
        `POST /api/policies/${id}/activate`,
        client.POST("/api/policies/{policy_id}/activate", { params: { path: { policy_id: id } }, signal }),
      ),

    experiments: (query: PageQuery = {}) =>
      call("GET /api/experiments", client.GET("/api/experiments", { params: { query }, signal })),
    experiment: (id: number) =>
      call(
        `GET /api/experiments/${id}`,
        client.GET("/api/experiments/{experiment_id}", { params: { path: { experiment_id: id } }, signal }),
      ),
    startExperiment: (body: ExperimentRequest) =>
      call("POST /api/experiments", client.POST("/api/experiments", { body, signal })),
    cancelExperiment: (id: number) =>
      call(
        `POST /api/experiments/${id}/cancel`,
        client.POST("/api/experiments/{experiment_id}/cancel", {
          params: { path: { experiment_id: id } },
          signal,
        }),
      ),

    thresholds: () => call("GET /api/vision/thresholds", client.GET("/api/vision/thresholds", { signal })),
    saveThresholds: (body: VisionThresholds) =>
      call("PUT /api/vision/thresholds", client.PUT("/api/vision/thresholds", { body, signal })),
  };
}
export type Api = ReturnType<typeof apiWith>;

/** The calls no view owns (the session, the rig's status, e-stop): never aborted by navigation. */
export const api = apiWith();

/** The addresses the browser fetches itself (downloads, images), with the session cookie. */
export const urls = {
  transitionsCsv: (id: number) => `/api/runs/${id}/transitions?format=csv`,
  /** The run's camera frames as an MP4 (byte ranges: the player seeks). */
  video: (id: number) => `/api/runs/${id}/video`,
  /** The run as an MCAP file for Foxglove (docs/foxglove.md). */
  mcap: (id: number) => `/api/runs/${id}/mcap`,
  /** The runs as a dataset, zipped: Parquet tables and a manifest for `gyre import`, or LeRobot's layout. */
  dataset: (ids: number[], layout: DatasetLayout = "gyre") =>
    `/api/datasets?run_ids=${ids.join(",")}${layout === "gyre" ? "" : `&layout=${layout}`}`,
  camera: () => `/api/camera.jpg?t=${Date.now()}`,
  mask: () => `/api/vision/mask.png?t=${Date.now()}`,
};
