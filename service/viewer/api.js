// The public HTTP API as the page calls it (docs/api.md), and the GIF's frames as bitmaps.

export class ApiError extends Error {
  constructor(status, error) {
    super(`${status} ${error.code || ""}${error.field ? ` (${error.field})` : ""}: ${error.message || ""}`);
    this.status = status;
    this.error = error;
  }
}

// The server's API key, when it needs one (VAORA_API_KEY): typed once into the key form, kept in this
// tab's sessionStorage (gone when the tab closes, never sent anywhere but this server).
const KEY = "vaora-api-key";
let asking = null; // the one pending request for a key, shared by every call that got a 401

function askKey() {
  asking ??= new Promise((resolve) => {
    const form = document.getElementById("key-form");
    const input = document.getElementById("api-key");
    form.hidden = false;
    input.focus();
    form.onsubmit = (event) => {
      event.preventDefault();
      sessionStorage.setItem(KEY, input.value.trim());
      input.value = "";
      form.hidden = true;
      asking = null;
      resolve();
    };
  });
  return asking;
}

// fetch with the key when one is kept; a 401 asks for the key and tries again.
async function send(path, init) {
  for (;;) {
    const key = sessionStorage.getItem(KEY);
    const headers = { ...(init.headers || {}), ...(key ? { authorization: `Bearer ${key}` } : {}) };
    const response = await fetch(path, { ...init, headers });
    if (response.status !== 401) return response;
    await askKey();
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
  const response = await send(path, init);
  const type = response.headers.get("content-type") || "";
  const data = type.includes("json") ? await response.json() : await response.arrayBuffer();
  if (!response.ok)
    throw new ApiError(response.status, (data && data.error) || { message: response.statusText });
  return data;
}

// A picture of the API as an <img> (fetched with the key, which an <img src> could not send).
export async function apiImage(path) {
  const bytes = await api(path);
  const url = URL.createObjectURL(new Blob([bytes]));
  const image = new Image();
  await new Promise((resolve, reject) => {
    image.onload = resolve;
    image.onerror = () => reject(new Error(`could not load ${path}`));
    image.src = url;
  });
  return image;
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
