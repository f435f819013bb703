/**
 * The live trace's data: H per frame, H̄ per revolution and the control signal over a trailing time window.
 */
import type { FrameMessage, RevolutionMessage } from "./types";

export interface TraceColumns {
  t_s: number[];
  frame: number[];
  h: (number | null)[];
  h_bar: (number | null)[];
  control: (number | null)[];
  run_id: (number | null)[];
}

function emptyColumns(): TraceColumns {
  return { t_s: [], frame: [], h: [], h_bar: [], control: [], run_id: [] };
}

export class TraceBuffer {
  private columns = emptyColumns();
  /** Goes up with every change, so a chart redraws only when there is something new. */
  version = 0;

  constructor(public windowSeconds: number) {}

  /** Widens or narrows the window; a wider one fills as new frames arrive. */
  setWindow(seconds: number): void {
    this.windowSeconds = seconds;
    this.version++;
  }

  get length(): number {
    return this.columns.t_s.length;
  }

  /** Seconds of the newest frame, or null when nothing arrived yet. */
  get latestT(): number | null {
    const ts = this.columns.t_s;
    return ts.length ? ts[ts.length - 1] : null;
  }

  addFrame(frame: FrameMessage): void {
    const latest = this.latestT;
    // Time going back means a new time base (the server restarted): start a new window.
    if (latest !== null && frame.t < latest) this.columns = emptyColumns();
    const cols = this.columns;
    cols.t_s.push(frame.t);
    cols.frame.push(frame.index);
    cols.h.push(frame.ok ? frame.h : null);
    cols.h_bar.push(null);
    cols.control.push(frame.action === null ? null : frame.action === "a1" ? 1 : 0);
    cols.run_id.push(frame.run_id);
    this.trim();
    this.version++;
  }

  /** Places the revolution's H̄ at its last frame (the revolution ends there). */
  addRevolution(revolution: RevolutionMessage): void {
    const n = this.length;
    if (n === 0 || revolution.h_bar === null || !revolution.valid) return;
    this.columns.h_bar[n - 1] = revolution.h_bar;
    this.version++;
  }

  private trim(): void {
    const ts = this.columns.t_s;
    const cutoff = ts[ts.length - 1] - this.windowSeconds;
    let drop = 0;
    while (drop < ts.length && ts[drop] < cutoff) drop++;
    if (drop === 0) return;
    for (const column of Object.values(this.columns) as unknown[][]) column.splice(0, drop);
  }

  /** A copy of the window's columns (what the chart shows and the CSV holds). */
  snapshot(): TraceColumns {
    const c = this.columns;
    return {
      t_s: c.t_s.slice(),
      frame: c.frame.slice(),
      h: c.h.slice(),
      h_bar: c.h_bar.slice(),
      control: c.control.slice(),
      run_id: c.run_id.slice(),
    };
  }
}

export function traceCsv(columns: TraceColumns): string {
  const header = "t_s,frame,h,h_bar,action,run_id";
  const rows = columns.t_s.map((t, i) =>
    [
      t,
      columns.frame[i],
      columns.h[i] ?? "",
      columns.h_bar[i] ?? "",
      columns.control[i] === null ? "" : columns.control[i] === 1 ? "a1" : "a0",
      columns.run_id[i] ?? "",
    ].join(","),
  );
  return [header, ...rows].join("\n") + "\n";
}
