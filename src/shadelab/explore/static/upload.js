// Scenes from the reader's computer: a .toml scene file and the mesh files it names (.obj with
// its .mtl, .stl, .ply, .off, .glb...), chosen with the file input or dropped on the explorer, go
// to the server in one {"op": "upload", "files": [{"name", "data": base64}]} message. The server
// checks them as the command line does; a refused upload gets the one-line error, and nothing
// else changes.

const CHUNK = 0x8000;               // bytes per String.fromCharCode call

// The bytes of ``buffer`` (an ArrayBuffer) in base64.
function base64Of(buffer) {
  const bytes = new Uint8Array(buffer);
  const parts = [];
  for (let i = 0; i < bytes.length; i += CHUNK) parts.push(String.fromCharCode(...bytes.subarray(i, i + CHUNK)));
  return btoa(parts.join(""));
}

// Send the files of a FileList (or an array of File).
export async function uploadFiles(ctx, files) {
  files = [...files];
  if (!files.length) return;
  const encoded = await Promise.all(files.map(async (file) => ({name: file.name, data: base64Of(await file.arrayBuffer())})));
  ctx.explorer.uploaded = files.map((f) => f.name);
  ctx.send({op: "upload", files: encoded});
}

// The file input, and dropping files anywhere on the explorer.
export function wireUpload(ctx) {
  const input = ctx.$("upload");
  input.addEventListener("change", () => {
    uploadFiles(ctx, input.files);
    input.value = "";
  });
  const target = ctx.container;
  const carriesFiles = (event) => event.dataTransfer && [...event.dataTransfer.types].includes("Files");
  target.addEventListener("dragover", (event) => {
    if (!carriesFiles(event)) return;
    event.preventDefault();
    event.dataTransfer.dropEffect = "copy";
    target.classList.add("dropping");
  });
  target.addEventListener("dragleave", (event) => { if (event.target === target || !target.contains(event.relatedTarget)) target.classList.remove("dropping"); });
  target.addEventListener("drop", (event) => {
    if (!carriesFiles(event)) return;
    event.preventDefault();
    target.classList.remove("dropping");
    uploadFiles(ctx, event.dataTransfer.files);
  });
}
