/** The camera panel: the newest annotated frame (ball, patch, H segment) reloaded while shown. */
import { api } from "../api";
import { h } from "../dom";

const REFRESH_MS = 250;
const RETRY_MS = 2000;

export function cameraPanel(): { element: HTMLElement; stop: () => void } {
  const image = h("img", { class: "camera", alt: "camera frame with the detection drawn", testid: "camera" });
  const note = h("div", { class: "muted camera-note" }, "waiting for the camera…");
  let timer: number | undefined;
  let stopped = false;
  const next = (delay: number) => {
    if (stopped) return;
    timer = window.setTimeout(() => {
      image.src = api.cameraUrl();
    }, delay);
  };
  image.onload = () => {
    note.hidden = true;
    image.classList.remove("missing");
    next(REFRESH_MS);
  };
  image.onerror = () => {
    note.hidden = false;
    note.textContent = "no camera image (retrying)";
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
