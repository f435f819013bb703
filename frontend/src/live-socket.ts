/**
 * One shared connection to `WS /api/live`, fanning messages out to listeners and reconnecting after a
 * drop with exponential backoff (1 s doubling to 30 s; back to 1 s once a connection has carried a
 * message). A close with 1013 (the server is at its cap of live clients) waits at least 15 s and says
 * so, with the server's reason.
 */
import type { LiveMessage } from "./types";

type Listener = (message: LiveMessage) => void;

export type LinkState =
  | { state: "connecting" }
  | { state: "open" }
  | { state: "down"; retryInMs: number }
  | { state: "full"; retryInMs: number; reason: string };
type StatusListener = (link: LinkState) => void;

export const TRY_AGAIN_LATER = 1013;
const FIRST_DELAY_MS = 1000;
const MAX_DELAY_MS = 30_000;
const FULL_DELAY_MS = 15_000;

/** How long to wait before reconnecting: `failures` closes in a row, the last with `code`. */
export function reconnectDelayMs(failures: number, code: number): number {
  const backoff = Math.min(MAX_DELAY_MS, FIRST_DELAY_MS * 2 ** Math.max(0, failures - 1));
  return code === TRY_AGAIN_LATER ? Math.max(FULL_DELAY_MS, backoff) : backoff;
}

export class LiveSocket {
  private socket: WebSocket | null = null;
  private running = false;
  private retry: number | undefined;
  /** Closes since the last connection that carried a message. */
  private failures = 0;
  private readonly listeners = new Set<Listener>();
  private readonly statusListeners = new Set<StatusListener>();
  link: LinkState = { state: "connecting" };

  constructor(private readonly url: string = LiveSocket.defaultUrl()) {}

  static defaultUrl(): string {
    const scheme = window.location.protocol === "https:" ? "wss" : "ws";
    return `${scheme}://${window.location.host}/api/live`;
  }

  get connected(): boolean {
    return this.link.state === "open";
  }

  /** Connects (the session cookie authenticates the handshake) and keeps reconnecting until `stop`. */
  start(): void {
    this.running = true;
    if (this.socket || this.retry !== undefined) return;
    this.connect();
  }

  stop(): void {
    this.running = false;
    window.clearTimeout(this.retry);
    this.retry = undefined;
    this.failures = 0;
    const socket = this.socket;
    this.socket = null;
    socket?.close();
    this.setLink({ state: "connecting" });
  }

  /** Registers a listener of every message; returns the function that removes it. */
  subscribe(listener: Listener): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }

  onStatus(listener: StatusListener): () => void {
    this.statusListeners.add(listener);
    listener(this.link);
    return () => this.statusListeners.delete(listener);
  }

  private connect(): void {
    this.retry = undefined;
    this.setLink({ state: "connecting" });
    const socket = new WebSocket(this.url);
    this.socket = socket;
    socket.onopen = () => this.setLink({ state: "open" });
    socket.onmessage = (event: MessageEvent<string>) => {
      this.failures = 0;
      let message: LiveMessage;
      try {
        message = JSON.parse(event.data) as LiveMessage;
      } catch {
        return;
      }
      for (const listener of this.listeners) listener(message);
    };
    socket.onclose = (event) => {
      if (this.socket !== socket) return; // stopped, or replaced
      this.socket = null;
      if (!this.running) return;
      const retryInMs = reconnectDelayMs(++this.failures, event.code);
      this.setLink(
        event.code === TRY_AGAIN_LATER
          ? { state: "full", retryInMs, reason: event.reason }
          : { state: "down", retryInMs },
      );
      this.retry = window.setTimeout(() => this.connect(), retryInMs);
    };
    socket.onerror = () => socket.close();
  }

  private setLink(link: LinkState): void {
    this.link = link;
    for (const listener of this.statusListeners) listener(link);
  }
}
