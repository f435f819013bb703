/**
 * A fit as a job: POST /api/models/jobs, then its stages from the live socket's `fit` messages, with a poll of
 * GET /api/models/jobs/{id} each second in case the socket is down or drops a message.
 */
import type { Api } from "./api";
import type { LiveSocket } from "./live-socket";
import type { FitJob, FitRequest } from "./types";

const POLL_MS = 1000;

/** What the fit does now, in words: its place in the queue while it waits, else its stage. */
export function describeStage(job: FitJob): string {
  const position = job.queue_position;
  if (position === null || position === undefined) return job.stage;
  return position === 1 ? "queued: next to run" : `queued: ${position - 1} fits to run before it`;
}

/** Whether `job` is a later state of the same fit than `shown` (messages and polls may cross). */
function isLater(job: FitJob, shown: FitJob | null): boolean {
  if (shown === null) return true;
  if (shown.status !== "running") return false;
  if (job.status !== "running") return true;
  if (job.done !== shown.done) return job.done > shown.done;
  if (job.total !== shown.total) return job.total > shown.total;
  // Waiting, a fit only moves up the queue, then leaves it (null, as if at place 0).
  return (job.queue_position ?? 0) <= (shown.queue_position ?? 0);
}

/**
 * Starts a fit and calls `onUpdate` with each later state of its job until it is done or failed; resolves with
 * the last state, or null when the signal of `api` (its view's) aborts first. A refused request (a 404 or
 * 422) throws its ApiError.
 */
export async function runFitJob(
  api: Api,
  live: LiveSocket,
  body: FitRequest,
  onUpdate: (job: FitJob) => void,
): Promise<FitJob | null> {
  const signal = api.signal;
  // Messages of any fit, kept until the POST answers with this job's id (the fit may be done by then).
  const early: FitJob[] = [];
  let jobId: number | null = null;
  let shown: FitJob | null = null;
  let finish: (job: FitJob | null) => void = () => undefined;
  const ended = new Promise<FitJob | null>((resolve) => (finish = resolve));
  const take = (job: FitJob) => {
    if (job.id !== jobId || !isLater(job, shown)) return;
    shown = job;
    onUpdate(job);
    if (job.status !== "running") finish(job);
  };
  const unsubscribe = live.subscribe((message) => {
    if (message.type !== "fit") return;
    if (jobId === null) early.push(message.job);
    else take(message.job);
  });
  const stop = () => finish(null);
  signal?.addEventListener("abort", stop);
  let poll: number | undefined;
  try {
    const started = await api.startFit(body);
    jobId = started.id;
    for (const job of [started, ...early]) take(job);
    poll = window.setInterval(() => {
      void api.fitJob(started.id).then(take, () => undefined);
    }, POLL_MS);
    return await ended;
  } finally {
    window.clearInterval(poll);
    unsubscribe();
    signal?.removeEventListener("abort", stop);
  }
}
