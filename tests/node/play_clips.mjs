// Plays every animation clip of a glTF file with three.js's AnimationMixer and prints, per clip, the
// local quaternion (x, y, z, w) of each node the clip rotates, at the times asked for.
//
//   node play_clips.mjs FILE.glb|FILE.gltf TIMES.json   ->  JSON on stdout
//
// TIMES.json: {"clip name": [seconds, ...], ...}; a clip not named there is not played.
// Output: {"clip name": {"node index": [[x, y, z, w], ...], ...}, ...}
// Images, textures and materials are dropped first: three's loaders need a DOM for images, and no
// rotation depends on them.
import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { AnimationMixer, LoopOnce } from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

function readGltf(path) {
  const bytes = readFileSync(path);
  if (bytes.readUInt32LE(0) === 0x46546c67) {  // "glTF": a GLB
    const jsonLength = bytes.readUInt32LE(12);
    const json = JSON.parse(bytes.subarray(20, 20 + jsonLength).toString('utf8'));
    const binStart = 20 + jsonLength;
    const bin = binStart < bytes.length ? bytes.subarray(binStart + 8, binStart + 8 + bytes.readUInt32LE(binStart)) : null;
    return { json, bin };
  }
  const json = JSON.parse(bytes.toString('utf8'));
  if ((json.buffers || []).length > 1) throw new Error('only one buffer is supported');
  let bin = null;
  if (json.buffers && json.buffers.length) {
    const uri = json.buffers[0].uri;
    bin = uri.startsWith('data:') ? Buffer.from(uri.split(',')[1], 'base64') : readFileSync(join(dirname(path), decodeURIComponent(uri)));
    delete json.buffers[0].uri;
  }
  return { json, bin };
}

function withoutImages(json) {
  delete json.images; delete json.textures; delete json.samplers; delete json.materials;
  for (const mesh of json.meshes || []) for (const primitive of mesh.primitives) delete primitive.material;
  if (json.extensionsUsed) json.extensionsUsed = json.extensionsUsed.filter((e) => !e.startsWith('KHR_texture') && !e.startsWith('KHR_materials'));
  if (json.extensionsRequired) json.extensionsRequired = json.extensionsRequired.filter((e) => !e.startsWith('KHR_texture') && !e.startsWith('KHR_materials'));
  return json;
}

function asGlb(json, bin) {
  const pad = (buffer, byte) => Buffer.concat([buffer, Buffer.alloc((4 - (buffer.length % 4)) % 4, byte)]);
  const jsonChunk = pad(Buffer.from(JSON.stringify(json), 'utf8'), 0x20);
  const chunks = [jsonChunk, 0x4e4f534a];
  const header = (length, type) => { const h = Buffer.alloc(8); h.writeUInt32LE(length, 0); h.writeUInt32LE(type, 4); return h; };
  const parts = [header(jsonChunk.length, chunks[1]), jsonChunk];
  if (bin) { const binChunk = pad(Buffer.from(bin), 0); parts.push(header(binChunk.length, 0x004e4942), binChunk); }
  const body = Buffer.concat(parts);
  const top = Buffer.alloc(12); top.writeUInt32LE(0x46546c67, 0); top.writeUInt32LE(2, 4); top.writeUInt32LE(12 + body.length, 8);
  const glb = Buffer.concat([top, body]);
  return glb.buffer.slice(glb.byteOffset, glb.byteOffset + glb.length);
}

const [path, timesPath] = process.argv.slice(2);
const times = JSON.parse(readFileSync(timesPath, 'utf8'));
const { json, bin } = readGltf(path);
new GLTFLoader().parse(asGlb(withoutImages(json), bin), '', (gltf) => {
  const nodeOf = (object) => { const a = gltf.parser.associations.get(object); return a ? a.nodes : undefined; };
  const byName = new Map();
  gltf.scene.traverse((object) => { if (nodeOf(object) !== undefined) byName.set(object.uuid, object); });
  const result = {};
  for (const clip of gltf.animations) {
    if (!(clip.name in times)) continue;
    const mixer = new AnimationMixer(gltf.scene);
    const action = mixer.clipAction(clip);
    action.setLoop(LoopOnce, 1); action.clampWhenFinished = true; action.play();
    const rotated = [];
    for (const track of clip.tracks) {
      if (!track.name.endsWith('.quaternion')) continue;
      const uuid = track.name.slice(0, -'.quaternion'.length);
      const object = byName.get(uuid) || gltf.scene.getObjectByProperty('uuid', uuid) || gltf.scene.getObjectByName(uuid);
      if (object) rotated.push(object);
    }
    const out = {};
    for (const object of rotated) out[nodeOf(object)] = [];
    for (const t of times[clip.name]) {
      // A LoopOnce action that reaches either end of its clip pauses (clampWhenFinished): reset it so
      // that every time asked for plays, in any order.
      action.reset();
      mixer.setTime(t);
      for (const object of rotated) { const q = object.quaternion; out[nodeOf(object)].push([q.x, q.y, q.z, q.w]); }
    }
    result[clip.name] = out;
    action.stop(); mixer.uncacheRoot(gltf.scene);
  }
  process.stdout.write(JSON.stringify(result));
}, (error) => { console.error(String(error && error.message || error)); process.exit(1); });
