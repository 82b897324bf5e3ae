#!/usr/bin/env python3
"""Generate the malformed-input corpus in this folder (run once; the files are committed).

Each file is tiny and broken in exactly one way. tests/it/malformed.rs runs the CLI on every
file and checks the message against its table. `good/` holds the valid pieces the broken
files lean on (a triangle OBJ, a small EXR with a variance channel).
"""
import base64, json, os, struct, zlib

HERE = os.path.dirname(os.path.abspath(__file__))
os.chdir(HERE)
os.makedirs("good", exist_ok=True)


def put(name, data):
    if isinstance(data, str):
        data = data.encode()
    with open(name, "wb") as f:
        f.write(data)


# ---------------------------------------------------------------- glTF
POS = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]


def tri_buffer(pos=POS, idx=(0, 1, 2)):
    b = b"".join(struct.pack("<3f", *p) for p in pos)
    b += struct.pack("<3H", *idx) + b"\0\0"
    return b


def gltf_doc(buf, uri=True, **over):
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.3, 0.3, 2.0]},
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.01}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "materials": [{"emissiveFactor": [1.0, 1.0, 1.0]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 6},
        ],
        "buffers": [{"byteLength": len(buf)}],
    }
    if uri:
        doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(buf).decode()
    for k, v in over.items():
        doc[k] = v
    return doc


def gltf(name, doc):
    put(name, json.dumps(doc))


def glb(doc, bin_=None):
    j = json.dumps(doc).encode()
    j += b" " * (-len(j) % 4)
    chunks = struct.pack("<I4s", len(j), b"JSON") + j
    if bin_ is not None:
        bin_ += b"\0" * (-len(bin_) % 4)
        chunks += struct.pack("<I4s", len(bin_), b"BIN\0") + bin_
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def png(w, h, rgb=b"\x80\x80\x80"):
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    ihdr = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    raw = b"".join(b"\0" + rgb * max(w, 1) for _ in range(min(h, 1)))
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def textured(uri):
    d = gltf_doc(tri_buffer())
    d["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    d["textures"] = [{"source": 0}]
    d["images"] = [{"uri": uri}]
    return d


B = tri_buffer()
gltf("gltf-not-json.gltf", {}) if False else put("gltf-not-json.gltf", "this is not JSON {")
put("gltf-truncated.gltf", json.dumps(gltf_doc(B))[:300])
d = gltf_doc(B); d["accessors"][0]["count"] = 1000
gltf("gltf-accessor-count-exceeds-view.gltf", d)
gltf("gltf-index-out-of-range.gltf", gltf_doc(tri_buffer(idx=(0, 1, 7))))
nan = float("nan")
gltf("gltf-nan-position.gltf", gltf_doc(tri_buffer(pos=[(nan, 0.0, 0.0)] + POS[1:])))
d = gltf_doc(B, uri=False); d["buffers"][0]["uri"] = "missing.bin"
gltf("gltf-buffer-file-missing.gltf", d)
d = gltf_doc(B); d["buffers"][0]["byteLength"] = 4096
gltf("gltf-buffer-shorter-than-declared.gltf", d)
d = gltf_doc(B); d["bufferViews"][1]["byteOffset"] = 4000
gltf("gltf-view-outside-buffer.gltf", d)
d = gltf_doc(B); d["nodes"][0]["mesh"] = 5
gltf("gltf-mesh-index-out-of-range.gltf", d)
d = gltf_doc(B); d["extensionsRequired"] = ["KHR_draco_mesh_compression"]; d["extensionsUsed"] = ["KHR_draco_mesh_compression"]
gltf("gltf-unsupported-required-extension.gltf", d)
d = gltf_doc(B); d["nodes"][0]["children"] = [0]
gltf("gltf-node-cycle.gltf", d)
gltf("gltf-texture-outside-folder.gltf", textured("../../../etc/passwd"))
gltf("gltf-texture-is-directory.gltf", textured("good"))
gltf("gltf-texture-absurd-size.gltf", textured("data:image/png;base64," + base64.b64encode(png(100000, 100000)).decode()))
gltf("gltf-texture-zero-size.gltf", textured("data:image/png;base64," + base64.b64encode(png(0, 0)).decode()))
gltf("gltf-texture-not-an-image.gltf", textured("data:image/png;base64," + base64.b64encode(b"GIF89a nope").decode()))
d = gltf_doc(B); d["accessors"][1]["componentType"] = 5126
gltf("gltf-float-indices.gltf", d)
d = gltf_doc(B); d["buffers"][0]["uri"] = "data:application/octet-stream;base64,@@@@"
gltf("gltf-bad-base64.gltf", d)

# ---------------------------------------------------------------- GLB
good_glb = glb(gltf_doc(B, uri=False), B)
put("glb-truncated-header.glb", good_glb[:10])
put("glb-truncated-chunk.glb", good_glb[:40])
put("glb-wrong-magic.glb", b"gLTX" + good_glb[4:])
put("glb-version-1.glb", good_glb[:4] + struct.pack("<I", 1) + good_glb[8:])
put("glb-length-exceeds-file.glb", good_glb[:8] + struct.pack("<I", len(good_glb) + 1000) + good_glb[12:])
put("glb-chunk-length-huge.glb", good_glb[:12] + struct.pack("<I", 0xFFFFFFF0) + good_glb[16:])
put("glb-missing-bin-chunk.glb", glb(gltf_doc(B, uri=False)))

# ---------------------------------------------------------------- OBJ / MTL
TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
put("good/tri.obj", "mtllib tri.mtl\n" + TRI + "usemtl white\nf 1 2 3\n")
put("good/tri.mtl", "newmtl white\nKd 0.8 0.8 0.8\nKe 10 10 10\n")
put("obj-index-out-of-range.obj", TRI + "f 1 2 9\n")
put("obj-negative-index-out-of-range.obj", TRI + "f -9 -8 -7\n")
put("obj-zero-index.obj", TRI + "f 0 1 2\n")
put("obj-bad-number.obj", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n")
put("obj-nan-position.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
put("obj-no-faces.obj", TRI)
put("obj-binary-garbage.obj", bytes(range(256)) * 2)
put("obj-mtl-outside-folder.obj", "mtllib ../../../etc/passwd.mtl\n" + TRI + "f 1 2 3\n")
put("obj-mtl-missing.obj", "mtllib nowhere.mtl\n" + TRI + "usemtl white\nf 1 2 3\n")
put("obj-broken-mtl.mtl", "newmtl white\nKd 0.8 zero 0.8\n")
put("obj-broken-mtl.obj", "mtllib obj-broken-mtl.mtl\n" + TRI + "usemtl white\nf 1 2 3\n")
# tobj 4.0.5 panics on a colour with fewer than 3 values (found by fuzz/obj)
put("obj-mtl-short-kd.mtl", "newmtl white\nKd 1\n")
put("obj-mtl-short-kd.obj", "mtllib obj-mtl-short-kd.mtl\n" + TRI + "usemtl white\nf 1 2 3\n")
put("obj-texture-outside-folder.mtl", "newmtl t\nKd 1 1 1\nmap_Kd ../../../etc/passwd\n")
put("obj-texture-outside-folder.obj", "mtllib obj-texture-outside-folder.mtl\n" + TRI + "usemtl t\nf 1 2 3\n")
put("obj-texture-is-directory.mtl", "newmtl t\nKd 1 1 1\nmap_Kd good\n")
put("obj-texture-is-directory.obj", "mtllib obj-texture-is-directory.mtl\n" + TRI + "usemtl t\nf 1 2 3\n")

# ---------------------------------------------------------------- TOML sidecars
CAM = '[camera]\nposition = [0.3, 0.3, 2.0]\nlook_at = [0.3, 0.3, 0.0]\nyfov_deg = 45.0\n'
put("toml-syntax-error.toml", 'geometry = "good/tri.obj"\n[camera\n')
put("toml-wrong-type.toml", 'geometry = "good/tri.obj"\n[render]\nspp = "many"\n')
put("toml-unknown-key.toml", 'geometry = "good/tri.obj"\nbrightness = 3\n')
put("toml-includes-itself.toml", 'geometry = "toml-includes-itself.toml"\n')
put("toml-includes-sidecar.toml", 'geometry = "toml-unknown-key.toml"\n')
put("toml-geometry-missing.toml", 'geometry = "good/nothere.obj"\n')
put("toml-no-geometry.toml", CAM)
put("toml-camera-degenerate.toml", 'geometry = "good/tri.obj"\n[camera]\nposition = [0, 0, 1]\nlook_at = [0, 0, 1]\nyfov_deg = 45.0\n')
put("toml-negative-units.toml", 'geometry = "good/tri.obj"\nmetres_per_unit = -1.0\n')
put("toml-diffusor-zero-normal.toml", 'geometry = "good/tri.obj"\n' + CAM + '[[diffusor]]\nname = "d"\nposition = [0, 0, 0.5]\nnormal = [0, 0, 0]\n')
put("toml-absurd-resolution.toml", 'geometry = "good/tri.obj"\n' + CAM + '[render]\nresolution = [200000, 200000]\n')
put("toml-absurd-spp.toml", 'geometry = "good/tri.obj"\n' + CAM + '[render]\nspp = 4000000000\nresolution = [4096, 4096]\n')
put("toml-zero-resolution.toml", 'geometry = "good/tri.obj"\n' + CAM + '[render]\nresolution = [0, 64]\n')

# ---------------------------------------------------------------- EXR
def exr(channels=("B", "G", "R", "variance"), w=4, h=2, window=None, value=1.0,
        pixel_type=2, truncate=None, offsets=None):
    def attr(name, typ, data):
        return name.encode() + b"\0" + typ.encode() + b"\0" + struct.pack("<i", len(data)) + data
    chl = b"".join(c.encode() + b"\0" + struct.pack("<iB3xii", pixel_type, 0, 1, 1) for c in sorted(channels)) + b"\0"
    x0, y0, x1, y1 = window or (0, 0, w - 1, h - 1)
    hdr = b"\x76\x2f\x31\x01" + struct.pack("<I", 2)
    hdr += attr("channels", "chlist", chl)
    hdr += attr("compression", "compression", b"\0")
    hdr += attr("dataWindow", "box2i", struct.pack("<4i", x0, y0, x1, y1))
    hdr += attr("displayWindow", "box2i", struct.pack("<4i", x0, y0, x1, y1))
    hdr += attr("lineOrder", "lineOrder", b"\0")
    hdr += attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
    hdr += attr("screenWindowCenter", "v2f", struct.pack("<2f", 0, 0))
    hdr += attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
    hdr += b"\0"
    lines = max(0, min(y1 - y0 + 1, h))
    line = b"".join(struct.pack("<f", value) * w for _ in channels)
    table_len = 8 * lines
    pos = len(hdr) + table_len
    table, blocks = b"", b""
    for y in range(lines):
        table += struct.pack("<Q", pos if offsets is None else offsets)
        blk = struct.pack("<ii", y0 + y, len(line)) + line
        blocks += blk
        pos += len(blk)
    data = hdr + table + blocks
    return data if truncate is None else data[:truncate]


put("good/ok.exr", exr())
put("exr-empty.exr", b"")
put("exr-wrong-magic.exr", b"\x76\x2f\x31\x02" + exr()[4:])
put("exr-truncated-header.exr", exr(truncate=60))
put("exr-truncated-pixels.exr", exr(truncate=len(exr()) - 40))
put("exr-missing-channels.exr", exr(channels=("A", "Z")))
put("exr-missing-blue.exr", exr(channels=("G", "R")))
put("exr-huge-declared-size.exr", exr(window=(0, 0, 99999, 99999), truncate=400))
put("exr-negative-size.exr", exr(window=(0, 0, -5, -5)))
put("exr-bad-offsets.exr", exr(offsets=0xFFFFFFFF))
put("exr-unknown-pixel-type.exr", exr(pixel_type=7))

# ---------------------------------------------------------------- diffusor JSON
put("json-syntax-error.json", '{"diffusors": [1, 2,')
put("json-empty-file.json", "")
put("json-empty-list.json", "[]")
put("json-negative-lux.json", "[300, -5]")
put("json-string-entry.json", '["300 lux"]')
put("json-no-diffusors-key.json", '{"readings": [300]}')
put("json-missing-illuminance.json", '{"diffusors": [{"name": "a", "lux": 3}]}')
put("json-number-out-of-range.json", "[1e999]")
put("json-deeply-nested.json", "[" * 1000 + "]" * 1000)
# obj-fuzz-*: crash inputs from fuzz/ (kept as found, not generated here).
print(len([f for f in os.listdir(".") if os.path.isfile(f) and not f.endswith(".py") and not f.endswith(".mtl")]), "broken files")
