/** What every view shares: the live stream and its trace window, the rig's state, the error banner. */
import type { Api } from "./api";
import type { ErrorBanner } from "./errors";
import type { LiveSocket } from "./live-socket";
import type { RigStatus } from "./rig-status";
import type { TraceBuffer } from "./trace-buffer";

export interface AppContext {
  live: LiveSocket;
  rig: RigStatus;
  errors: ErrorBanner;
  /** The live trace's window, filled while any view is shown. */
  trace: TraceBuffer;
  /** The API; a view's own is aborted (its `signal` fires) when the view is left. */
  api: Api;
}

/** A view draws itself into `root` and returns the function that tears it down. */
export type View = (root: HTMLElement, ctx: AppContext, args: string[]) => () => void;
