// The public HTTP API as the page calls it (docs/api.md), and the GIF's frames as bitmaps.

export class ApiError extends Error {
  constructor(status, error) {
    super(`${status} ${error.code || ""}${error.field ? ` (${error.field})` : ""}: ${error.message || ""}`);
    this.status = status;
    this.error = error;
  }
}

export async function api(path, body) {
  const init =
    body === undefined
      ? {}
      : {
          method: "POST",
          headers: { "content-type": "application/json" },
          body: JSON.stringify(body),
        };
  const response = await fetch(path, init);
  const type = response.headers.get("content-type") || "";
  const data = type.includes("json") ? await response.json() : await response.arrayBuffer();
  if (!response.ok)
    throw new ApiError(response.status, (data && data.error) || { message: response.statusText });
  return data;
}

// The GIF's frames as bitmaps (WebCodecs ImageDecoder), so the page can step, scrub and mark them.
export async function decodeGif(bytes) {
  if (!("ImageDecoder" in window)) return null;
  const decoder = new ImageDecoder({ data: bytes, type: "image/gif" });
  await decoder.tracks.ready;
  const frames = [];
  for (let i = 0; i < decoder.tracks.selectedTrack.frameCount; i++) {
    const { image } = await decoder.decode({ frameIndex: i });
    frames.push(await createImageBitmap(image));
    image.close();
  }
  decoder.close();
  return frames;
}
