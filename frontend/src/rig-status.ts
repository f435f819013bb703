/** The rig's state (GET /api/rig), polled and refreshed on live `run` messages, shared by every view. */
import { api } from "./api";
import type { LiveSocket } from "./live-socket";
import type { Rig, Run } from "./types";

type Listener = (rig: Rig) => void;

const POLL_PERIOD_MS = 1000;

export class RigStatus {
  private readonly listeners = new Set<Listener>();
  private readonly runListeners = new Set<(run: Run) => void>();
  current: Rig | null = null;
  private poll: number | undefined;

  constructor(live: LiveSocket) {
    live.subscribe((message) => {
      if (message.type !== "run") return;
      for (const listener of this.runListeners) listener(message.run);
      if (message.run.status !== "running") void this.refresh();
      else if (this.current && this.current.run_id === message.run.id) {
        this.set({ ...this.current, run: message.run });
      }
    });
  }

  /** Polls the rig's state until `stop`. */
  start(): void {
    this.stop();
    void this.refresh();
    this.poll = window.setInterval(() => void this.refresh(), POLL_PERIOD_MS);
  }

  stop(): void {
    window.clearInterval(this.poll);
    this.poll = undefined;
  }

  /**
   * Fetches the rig's state; when the server is unreachable the last state stays (the header shows the link
   * down).
   */
  async refresh(): Promise<void> {
    const rig = await api.rig().catch(() => null);
    if (rig) this.set(rig);
  }

  /** Takes a rig state the server returned from an action (estop, reset, stop). */
  set(rig: Rig): void {
    this.current = rig;
    for (const listener of this.listeners) listener(rig);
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
}
