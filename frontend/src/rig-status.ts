/**
 * The rig's state (GET /api/rig), polled and refreshed on live `run` messages, shared by every view.
 *
 * The state shown is never older than the state known: one poll is in flight at a time, every answer
 * carries the sequence number it was sent with, and an answer older than the one shown is dropped. An
 * action's answer (e-stop, reset, stop) is numbered when it arrives, so it counts as newer than any
 * poll sent before it: a poll answered before an e-stop cannot put "idle" back over "estop".
 */
import { apiWith } from "./api";
import type { LiveSocket } from "./live-socket";
import type { Rig, Run } from "./types";

type Listener = (rig: Rig) => void;

const POLL_PERIOD_MS = 1000;
// A poll the server has not answered by then is given up, so that the next one can go.
const POLL_TIMEOUT_MS = 5000;

export class RigStatus {
  private readonly listeners = new Set<Listener>();
  private readonly runListeners = new Set<(run: Run) => void>();
  current: Rig | null = null;
  private poll: number | undefined;
  private polling = false;
  /** The calls of the poll in flight: aborted by `stop`, or when the server takes too long. */
  private pollCalls: AbortController | null = null;
  /** The number of the newest poll sent or action answer taken, and of the state shown. */
  private sequence = 0;
  private shownSequence = 0;
  private inFlight: Promise<void> | null = null;
  private again = false;

  constructor(live: LiveSocket) {
    live.subscribe((message) => {
      if (message.type !== "run") return;
      for (const listener of this.runListeners) listener(message.run);
      if (message.run.status !== "running") void this.refresh();
      else if (this.current && this.current.run_id === message.run.id) {
        this.show(this.shownSequence, { ...this.current, run: message.run });
      }
    });
  }

  /** Polls the rig's state until `stop`. */
  start(): void {
    this.stop();
    this.polling = true;
    void this.refresh();
    this.poll = window.setInterval(() => {
      if (this.inFlight === null) void this.refresh();
    }, POLL_PERIOD_MS);
  }

  /** Stops polling and gives up the poll in flight. */
  stop(): void {
    window.clearInterval(this.poll);
    this.poll = undefined;
    this.polling = false;
    this.again = false;
    this.pollCalls?.abort();
  }

  /**
   * Fetches the rig's state; while a poll is in flight, another follows it (its answer may predate what
   * the caller knows changed). When the server is unreachable the last state stays (the header shows the
   * link down).
   */
  refresh(): Promise<void> {
    if (this.inFlight !== null) {
      this.again = true;
      return this.inFlight;
    }
    const sequence = ++this.sequence;
    const calls = new AbortController();
    this.pollCalls = calls;
    const timeout = window.setTimeout(() => calls.abort(), POLL_TIMEOUT_MS);
    const pending = apiRig(calls.signal)
      .then((rig) => {
        if (rig && !calls.signal.aborted) this.show(sequence, rig);
      })
      .finally(() => {
        window.clearTimeout(timeout);
        this.inFlight = null;
        this.pollCalls = null;
        if (this.again && this.polling) {
          this.again = false;
          void this.refresh();
        }
      });
    this.inFlight = pending;
    return pending;
  }

  /** Takes a rig state the server returned from an action (estop, reset, stop): newer than any poll sent. */
  set(rig: Rig): void {
    this.show(++this.sequence, rig);
  }

  subscribe(listener: Listener): () => void {
    this.listeners.add(listener);
    if (this.current) listener(this.current);
    return () => this.listeners.delete(listener);
  }

  /** Listens to every run update the live stream announces (start, each revolution, end). */
  onRun(listener: (run: Run) => void): () => void {
    this.runListeners.add(listener);
    return () => this.runListeners.delete(listener);
  }

  private show(sequence: number, rig: Rig): void {
    if (sequence < this.shownSequence) return;
    this.shownSequence = sequence;
    this.current = rig;
    for (const listener of this.listeners) listener(rig);
  }
}

function apiRig(signal: AbortSignal): Promise<Rig | null> {
  return apiWith(signal)
    .rig()
    .catch(() => null);
}
