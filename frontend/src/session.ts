/**
 * Who is signed in. A `?token=` in the address bar is exchanged for the session cookie (POST /api/session)
 * and dropped from the address bar at once; without one, an existing cookie is asked for its role
 * (GET /api/session). A refused token, a 401 from any call, and signing out all end in "signed out".
 */
import { ApiError, api, onSignedOut } from "./api";
import type { Role } from "./types";

export type SessionState =
  { signedIn: true; role: Role; cookie: boolean } | { signedIn: false; message: string | null };

type Listener = (state: SessionState) => void;

export class Session {
  private readonly listeners = new Set<Listener>();
  state: SessionState = { signedIn: false, message: null };

  constructor() {
    onSignedOut((message) => {
      if (this.state.signedIn) this.end(`signed out: ${message}`);
    });
  }

  /** Signs in with the address bar's token, or finds the session the cookie already holds. */
  async start(): Promise<void> {
    const token = takeUrlToken();
    if (token !== null) {
      await this.signIn(token);
      return;
    }
    try {
      const session = await api.session();
      this.begin(session.role, session.csrf_token);
    } catch (err) {
      this.end(err instanceof ApiError && err.status === 401 ? null : errorText(err));
    }
  }

  async signIn(token: string): Promise<void> {
    try {
      const session = await api.signIn(token);
      this.begin(session.role, session.csrf_token);
    } catch (err) {
      this.end(errorText(err));
    }
  }

  async signOut(): Promise<void> {
    await api.signOut().catch(() => undefined);
    this.end("signed out");
  }

  /** Listens to every change of state from `start` on. */
  subscribe(listener: Listener): () => void {
    this.listeners.add(listener);
    return () => this.listeners.delete(listener);
  }

  /** `csrfToken` is null when no session cookie signed in (a token header, or --no-auth). */
  private begin(role: Role, csrfToken: string | null): void {
    this.set({ signedIn: true, role, cookie: csrfToken !== null });
  }

  private end(message: string | null): void {
    this.set({ signedIn: false, message });
  }

  private set(state: SessionState): void {
    this.state = state;
    for (const listener of this.listeners) listener(state);
  }
}

/** The `token` query parameter, removed from the address bar (and so from its history entry). */
function takeUrlToken(): string | null {
  const url = new URL(window.location.href);
  const token = url.searchParams.get("token");
  if (token === null) return null;
  url.searchParams.delete("token");
  window.history.replaceState(window.history.state, "", url);
  return token;
}

function errorText(err: unknown): string {
  return err instanceof Error ? err.message : String(err);
}
