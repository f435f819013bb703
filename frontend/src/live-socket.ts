/** One shared connection to `WS /api/live`, reconnecting after drops, fanning messages out to listeners. */
import type { LiveMessage } from "./types";

type Listener = (message: LiveMessage) => void;
type StatusListener = (connected: boolean) => void;

const RECONNECT_DELAY_MS = 1000;

export class LiveSocket {
  private socket: WebSocket | null = null;
  private running = false;
  private readonly listeners = new Set<Listener>();
  private readonly statusListeners = new Set<StatusListener>();
  connected = false;

  constructor(private readonly url: string = LiveSocket.defaultUrl()) {}

  static defaultUrl(): string {
    const scheme = window.location.protocol === "https:" ? "wss" : "ws";
    return `${scheme}://${window.location.host}/api/live`;
  }

  /** Connects (the session cookie authenticates the handshake) and keeps reconnecting until `stop`. */
  start(): void {
    this.running = true;
    if (this.socket) return;
    const socket = new WebSocket(this.url);
    this.socket = socket;
    socket.onopen = () => this.setConnected(true);
    socket.onmessage = (event: MessageEvent<string>) => {
      let message: LiveMessage;
      try {
        message = JSON.parse(event.data) as LiveMessage;
      } catch {
        return;
      }
      for (const listener of this.listeners) listener(message);
    };
    socket.onclose = () => {
      this.socket = null;
      this.setConnected(false);
      window.setTimeout(() => this.running && this.start(), RECONNECT_DELAY_MS);
    };
    socket.onerror = () => socket.close();
  }

  stop(): void {
    this.running = false;
    this.socket?.close();
  }

  /** Registers a listener of every message; returns the function that removes it. */
  subscribe(listener: Listener): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }

  onStatus(listener: StatusListener): () => void {
    this.statusListeners.add(listener);
    listener(this.connected);
    return () => this.statusListeners.delete(listener);
  }

  private setConnected(connected: boolean): void {
    this.connected = connected;
    for (const listener of this.statusListeners) listener(connected);
  }
}
