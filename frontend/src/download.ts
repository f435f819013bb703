/** Saves what the browser holds (a CSV of the live window, a fetched dataset) as a file download. */

export function downloadBlob(filename: string, blob: Blob): void {
  const url = URL.createObjectURL(blob);
  const link = document.createElement("a");
  link.href = url;
  link.download = filename;
  document.body.appendChild(link);
  link.click();
  link.remove();
  window.setTimeout(() => URL.revokeObjectURL(url), 1000);
}

export function downloadText(filename: string, text: string, type = "text/csv"): void {
  downloadBlob(filename, new Blob([text], { type }));
}
