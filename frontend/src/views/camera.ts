/**
 * The camera panel: the newest annotated frame (ball, patch, H segment) reloaded while shown; with other
 * options, any image of the newest frame (the calibration mask).
 */
import { urls } from "../api";
import { h } from "../dom";

const REFRESH_MS = 250;
const RETRY_MS = 2000;

export interface ImageFeed {
  /** The image's URL, new on every call so the browser fetches the newest frame. */
  url: () => string;
  testid: string;
  alt: string;
  /** What the note over the box says before the first image, and when one fails to load. */
  waiting: string;
  missing: string;
}

const CAMERA: ImageFeed = {
  url: urls.camera,
  testid: "camera",
  alt: "camera frame with the detection drawn",
  waiting: "waiting for the camera…",
  missing: "no camera image (retrying)",
};

export function cameraPanel(feed: ImageFeed = CAMERA): { element: HTMLElement; stop: () => void } {
  const image = h("img", { class: "camera", alt: feed.alt, testid: feed.testid, "data-loads": 0 });
  const note = h("div", { class: "muted camera-note" }, feed.waiting);
  let timer: number | undefined;
  let stopped = false;
  let loads = 0;
  const next = (delay: number) => {
    if (stopped) return;
    timer = window.setTimeout(() => {
      image.src = feed.url();
    }, delay);
  };
  image.onload = () => {
    note.hidden = true;
    image.classList.remove("missing");
    image.dataset.loads = String(++loads);
    image.dataset.size = `${image.naturalWidth}x${image.naturalHeight}`;
    next(REFRESH_MS);
  };
  image.onerror = () => {
    note.hidden = false;
    note.textContent = feed.missing;
    image.classList.add("missing");
    next(RETRY_MS);
  };
  next(0);
  return {
    element: h("div", { class: "camera-box" }, image, note),
    stop: () => {
      stopped = true;
      window.clearTimeout(timer);
    },
  };
}
