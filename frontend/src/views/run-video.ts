/**
 * A run's video beside its H trace, in step: clicking or dragging on the trace seeks the video to that
 * frame, playing moves a cursor along the trace, and the frame's detected ball and patch are drawn over
 * the image. Frame row k's image is at `video_pts` × the video's frame period (GET /api/runs/{id}/video);
 * the video's first frames, before the run's first row, are its lead-in (the holds before the first
 * transition).
 */
import uPlot from "uplot";
import { allPages, urls } from "../api";
import { axis, colors, fitWidth, initialWidth } from "../charts/common";
import type { AppContext } from "../context";
import { h } from "../dom";
import type { Frame, Run } from "../types";

const HEIGHT_PX = 220;
const BALL_COLOUR = "#facc15";
const PATCH_COLOUR = "#ec4899";
const MARK_RADIUS_PX = 4;
const PLAYABLE = new Set(["complete", "interrupted", "failed"]);

/** The frames of a run on the video's clock: each row's time in the video, and the row at a time. */
export class FrameClock {
  /** Each row's start in the video (s), increasing: rows without an image (dropped) are left out. */
  private readonly starts: number[];
  private readonly rows: Frame[];

  constructor(
    frames: Frame[],
    readonly periodS: number,
  ) {
    this.rows = frames.filter((frame) => frame.video_pts !== null && frame.video_pts !== undefined);
    this.starts = this.rows.map((frame) => (frame.video_pts as number) * periodS);
  }

  get length(): number {
    return this.rows.length;
  }

  /** The time to seek to for a row: the middle of its frame, so that the player shows that frame. */
  timeOf(frame: Frame): number {
    return ((frame.video_pts as number) + 0.5) * this.periodS;
  }

  /** The row whose image the video shows at `seconds`: the last one starting at or before it (null in
   * the lead-in, before the first row). */
  frameAt(seconds: number): Frame | null {
    let low = 0;
    let high = this.starts.length - 1;
    let found = -1;
    const at = seconds + 1e-6;
    while (low <= high) {
      const mid = (low + high) >> 1;
      if (this.starts[mid] <= at) {
        found = mid;
        low = mid + 1;
      } else high = mid - 1;
    }
    return found < 0 ? null : this.rows[found];
  }
}

/** The H trace of the run's frames (s since the first), with a cursor at the frame shown. */
class FrameTrace {
  readonly chart: uPlot;
  private readonly cursor: HTMLElement;
  private readonly unfit: () => void;

  constructor(
    container: HTMLElement,
    private readonly frames: Frame[],
    onPick: (index: number) => void,
  ) {
    const t0 = frames.length ? frames[0].t : 0;
    const times = frames.map((frame) => frame.t - t0);
    this.chart = new uPlot(
      {
        width: initialWidth(container),
        height: HEIGHT_PX,
        legend: { show: false },
        cursor: { drag: { x: false, y: false }, points: { show: false } },
        scales: { x: { time: false } },
        axes: [axis("t (s since the run's first frame)"), axis("H (px)", { size: 50 })],
        series: [{}, { label: "H per frame", stroke: colors.h, width: 1, points: { show: false } }],
      },
      [times, frames.map((frame) => frame.h ?? null)],
      container,
    );
    this.cursor = h("div", { class: "trace-cursor", testid: "trace-cursor" });
    this.chart.over.append(this.cursor);
    const pick = (event: MouseEvent) => {
      const seconds = this.chart.posToVal(event.offsetX, "x");
      onPick(nearest(times, seconds));
    };
    let dragging = false;
    this.chart.over.addEventListener("mousedown", (event) => {
      dragging = true;
      pick(event);
    });
    this.chart.over.addEventListener("mousemove", (event) => {
      if (dragging) pick(event);
    });
    window.addEventListener("mouseup", () => {
      dragging = false;
    });
    this.unfit = fitWidth(this.chart, container, HEIGHT_PX);
  }

  /** Put the cursor at the frame `index` (of the run's rows), or hide it (null). */
  show(index: number | null): void {
    if (index === null) {
      this.cursor.hidden = true;
      delete this.cursor.dataset.index;
      return;
    }
    const frame = this.frames[index];
    const left = this.chart.valToPos(frame.t - this.frames[0].t, "x");
    this.cursor.hidden = false;
    this.cursor.style.left = `${left}px`;
    this.cursor.dataset.index = String(frame.index);
  }

  destroy(): void {
    this.unfit();
    this.chart.destroy();
  }
}

function nearest(sorted: number[], value: number): number {
  let best = 0;
  for (let i = 1; i < sorted.length; i++) {
    if (Math.abs(sorted[i] - value) < Math.abs(sorted[best] - value)) best = i;
    else if (sorted[i] > value) break;
  }
  return best;
}

/** A white ring with a dot of the blob's colour at a centroid: seen over the blob's own colour too. */
function mark(context: CanvasRenderingContext2D, point: number[] | null | undefined, colour: string): void {
  if (!point) return;
  context.beginPath();
  context.arc(point[0], point[1], MARK_RADIUS_PX, 0, 2 * Math.PI);
  context.lineWidth = 1.5;
  context.strokeStyle = "#ffffff";
  context.stroke();
  context.beginPath();
  context.arc(point[0], point[1], 1.5, 0, 2 * Math.PI);
  context.fillStyle = colour;
  context.fill();
}

/** The panel, or a line saying why there is no video to play. */
export function runVideoPanel(ctx: AppContext, run: Run): { element: HTMLElement; stop: () => void } {
  const video = run.video;
  const panel = h("section", { class: "panel", testid: "run-video" }, h("h2", {}, "What the camera saw"));
  if (!video || !PLAYABLE.has(video.status)) {
    const why = !video
      ? "This run has no video (recorded with GYRE_VIDEO=off, before videos were kept, or pruned)."
      : video.status === "recording"
        ? "Its video is still being written; reload the page in a moment."
        : "Its video holds no frame.";
    panel.append(h("p", { class: "muted", testid: "run-video-none" }, why));
    return { element: panel, stop: () => undefined };
  }
  const player = h("video", {
    class: "run-video",
    testid: "run-video-player",
    src: urls.video(run.id),
    controls: true,
    muted: true,
    playsinline: true,
    preload: "auto",
  });
  const overlay = h("canvas", { class: "run-video-overlay", testid: "run-video-overlay" });
  overlay.width = video.width_px ?? 160;
  overlay.height = video.height_px ?? 120;
  const shown = h("div", { class: "muted small", testid: "video-frame" }, "loading the frames…");
  const traceBox = h("div", { class: "chart", testid: "run-trace" });
  panel.append(
    h(
      "div",
      { class: "run-video-layout" },
      h("div", { class: "run-video-box" }, player, overlay),
      h("div", { class: "run-video-trace" }, traceBox, shown),
    ),
    h(
      "p",
      { class: "muted small" },
      `Click or drag on the trace to see that frame; the video plays at the rig's pace (a frame every ` +
        `${Math.round(video.frame_period_s * 1000)} ms)${video.dropped_frames ? `; ${video.dropped_frames} frames were dropped by the encoder` : ""}.`,
    ),
  );
  let trace: FrameTrace | null = null;
  let stopped = false;
  let handle = 0;
  void (async () => {
    const frames = await ctx.errors.guard(`Load the frames of run ${run.id}`, () =>
      allPages((query) => ctx.api.frames(run.id, query)),
    );
    if (!frames || stopped) return;
    const clock = new FrameClock(frames, video.frame_period_s);
    const position = new Map(frames.map((frame, i) => [frame.index, i]));
    trace = new FrameTrace(traceBox, frames, (i) => {
      if (frames[i].video_pts === null) return;
      player.pause();
      player.currentTime = clock.timeOf(frames[i]);
    });
    const draw = () => {
      const frame = clock.frameAt(player.currentTime);
      const context = overlay.getContext("2d");
      context?.clearRect(0, 0, overlay.width, overlay.height);
      if (frame === null) {
        trace?.show(null);
        shown.textContent = clock.length
          ? "lead-in: before the run's first transition"
          : "no frame in the video";
        shown.dataset.index = "";
        return;
      }
      if (context) {
        mark(context, frame.ball, BALL_COLOUR);
        mark(context, frame.patch, PATCH_COLOUR);
      }
      trace?.show(position.get(frame.index) ?? null);
      shown.dataset.index = String(frame.index);
      shown.textContent =
        `frame ${frame.index} · revolution ${frame.revolution} · ` +
        (frame.h === null || frame.h === undefined ? "H not measured" : `H ${frame.h.toFixed(1)} px`);
    };
    // While playing, at every animation frame: the cursor and the marks move with the picture.
    const follow = () => {
      draw();
      if (!stopped && !player.paused) handle = window.requestAnimationFrame(follow);
    };
    player.addEventListener("play", follow);
    for (const event of ["seeked", "loadeddata", "timeupdate", "pause"]) player.addEventListener(event, draw);
    draw();
  })();
  return {
    element: panel,
    stop: () => {
      stopped = true;
      window.cancelAnimationFrame(handle);
      player.pause();
      player.removeAttribute("src");
      player.load();
      trace?.destroy();
    },
  };
}
