#!/usr/bin/env python3
"""Generate tonemeter's test scenes (self-contained glTF 2.0) and scenes/README.md.

Usage:
    python3 scripts/make_scenes.py            # (re)write scenes/*.gltf and scenes/README.md
    python3 scripts/make_scenes.py --check    # regenerate into a temp dir, validate, fail on any difference
    python3 scripts/make_scenes.py --out DIR  # write into DIR instead of scenes/
    python3 scripts/make_scenes.py --preview DIR  # also write crude first-hit PNG previews (80x60) into DIR

Python 3.11 standard library only. Output is deterministic: sorted JSON keys, floats rounded to
fixed precision before they are written (JSON: 6 significant digits; buffer: micrometres, then
float32), one base64 data-URI buffer per file.

Conventions (see scenes/README.md): metres, +Y up; camera on a node looking along local -Z;
matte = metallic 0 / roughness 1; emission = emissiveFactor x KHR_materials_emissive_strength
= cd/m^2 per linear Rec.709 channel, one-sided on the CCW front face; diffusors are nodes with
extras.diffusor, 1 mm off the surface they meter (or in free air).
"""
import base64
import json
import math
import os
import struct
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCENES_DIR = os.path.join(ROOT, "scenes")

# --------------------------------------------------------------------------------------------
# small vector helpers (tuples of 3 floats)


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def length(a):
    return math.sqrt(dot(a, a))


def norm(a):
    n = length(a)
    return (a[0] / n, a[1] / n, a[2] / n)


def rot_y(v, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2])


def lum(rgb):
    """Rec.709 luminance weights (as in docs/operators.md)."""
    return 0.21263901 * rgb[0] + 0.71516868 * rgb[1] + 0.07219232 * rgb[2]


X = (1.0, 0.0, 0.0)
Y = (0.0, 1.0, 0.0)
Z = (0.0, 0.0, 1.0)
NX, NY, NZ = (-1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0)


def f6(x):
    """Fixed JSON float formatting: 6 significant digits (0.0 for tiny values)."""
    x = float(x)
    if abs(x) < 1e-12:
        return 0.0
    return float("%.6g" % x)


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def um(x):
    """Round to micrometres (1e-6) before float32, so libm ulps cannot change the bytes."""
    v = round(x, 6)
    return 0.0 if v == 0 else v


# --------------------------------------------------------------------------------------------
# scene building


class Mesh:
    def __init__(self, name, material):
        self.name = name
        self.material = material
        self.pos = []
        self.nrm = []
        self.tri = []

    def quad(self, p, n):
        """p: 4 corners, CCW seen from the front (the side n points to)."""
        g = norm(cross(sub(p[1], p[0]), sub(p[2], p[0])))
        assert dot(g, n) > 0.999, (self.name, g, n)
        b = len(self.pos)
        self.pos += list(p)
        self.nrm += [n] * 4
        self.tri += [(b, b + 1, b + 2), (b, b + 2, b + 3)]

    def smooth_tri(self, i0, i1, i2):
        """Add a triangle over existing smooth vertices, wound so its front matches the normals."""
        p0, p1, p2 = self.pos[i0], self.pos[i1], self.pos[i2]
        g = cross(sub(p1, p0), sub(p2, p0))
        if length(g) < 1e-12:
            return
        nav = add(add(self.nrm[i0], self.nrm[i1]), self.nrm[i2])
        if dot(g, nav) < 0:
            i1, i2 = i2, i1
        self.tri.append((i0, i1, i2))


def rect_corners(c, n, u, hu, hv):
    """Corners of a rectangle centred at c with front normal n, half-sizes hu along u, hv along n x u.
    CCW as seen from the front."""
    v = cross(n, u)
    return [
        add(add(c, mul(u, -hu)), mul(v, -hv)),
        add(add(c, mul(u, hu)), mul(v, -hv)),
        add(add(c, mul(u, hu)), mul(v, hv)),
        add(add(c, mul(u, -hu)), mul(v, hv)),
    ]


def rect_from_bounds(axis, value, n, lo, hi):
    """Axis-aligned rectangle in the plane coord[axis] = value, spanning lo..hi in the other two axes
    (lo/hi are 3-tuples; their coordinate on `axis` is ignored). Returns CCW corners seen from n."""
    a1, a2 = [i for i in range(3) if i != axis]

    def pt(s, t):
        p = [0.0, 0.0, 0.0]
        p[axis] = value
        p[a1] = s
        p[a2] = t
        return tuple(p)

    pts = [pt(lo[a1], lo[a2]), pt(hi[a1], lo[a2]), pt(hi[a1], hi[a2]), pt(lo[a1], hi[a2])]
    g = cross(sub(pts[1], pts[0]), sub(pts[2], pts[0]))
    if dot(g, n) < 0:
        pts = [pts[0], pts[3], pts[2], pts[1]]
    return pts


class Scene:
    def __init__(self, name, title):
        self.name = name
        self.title = title
        self.materials = []  # list of dict
        self.mat_index = {}
        self.mat_info = {}  # name -> (base, emission L or None)
        self.meshes = []
        self.camera = None
        self.diffusors = []
        self.sources = []  # for the expected-illuminance arithmetic
        self.sky = None
        self.readme = ""
        self.expect_emitter_visible = False  # camera may see emitters (window / lamp)
        self.open_scene = False  # no enclosing room (indirect estimate not meaningful)
        self.watch = {}  # mesh name -> (min, max) pixels it must cover at 160 x 120

    # materials -------------------------------------------------------------------------
    def matte(self, name, base, metallic=0.0, roughness=1.0):
        if name in self.mat_index:
            return self.mat_index[name]
        m = {
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [f6(base[0]), f6(base[1]), f6(base[2]), 1.0],
                "metallicFactor": f6(metallic),
                "roughnessFactor": f6(roughness),
            },
            "doubleSided": True,
        }
        self.mat_index[name] = len(self.materials)
        self.mat_info[name] = (tuple(base), metallic, roughness, None)
        self.materials.append(m)
        return self.mat_index[name]

    def emitter(self, name, L, color=(1.0, 1.0, 1.0), double_sided=False):
        assert max(color) <= 1.0 and abs(max(color) - 1.0) < 1e-12
        m = {
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [0.0, 0.0, 0.0, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0,
            },
            "emissiveFactor": [f6(c) for c in color],
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": f6(L)}},
            "doubleSided": bool(double_sided),
        }
        self.mat_index[name] = len(self.materials)
        self.mat_info[name] = ((0.0, 0.0, 0.0), 0.0, 1.0, (L, color))
        self.materials.append(m)
        return self.mat_index[name]

    def mesh(self, name, material):
        m = Mesh(name, self.mat_index[material])
        self.meshes.append(m)
        return m

    # geometry --------------------------------------------------------------------------
    def rect(self, name, material, corners, n):
        m = self.mesh(name, material)
        m.quad(corners, n)
        return m

    def box(self, name, material, cx, cz, w, d, y0, y1, yaw=0.0):
        """Closed box, outward normals: footprint w (local x) by d (local z), centre (cx, cz), rotated
        by yaw (radians, about +Y), from y0 to y1."""
        m = self.mesh(name, material)
        hw, hd, hh = w / 2.0, d / 2.0, (y1 - y0) / 2.0
        cy = (y0 + y1) / 2.0
        faces = [  # (local centre offset, local normal, local u, hu, hv)
            ((0, hh, 0), Y, X, hw, hd),
            ((0, -hh, 0), NY, X, hw, hd),
            ((hw, 0, 0), X, Z, hd, hh),
            ((-hw, 0, 0), NX, Z, hd, hh),
            ((0, 0, hd), Z, X, hw, hh),
            ((0, 0, -hd), NZ, X, hw, hh),
        ]
        for off, n, u, hu, hv in faces:
            c = add((cx, cy, cz), rot_y(off, yaw))
            nn, uu = rot_y(n, yaw), rot_y(u, yaw)
            m.quad(rect_corners(c, nn, uu, hu, hv), nn)
        return m

    def sphere(self, name, material, c, r, nu=32, nv=16):
        m = self.mesh(name, material)
        for i in range(nv + 1):
            th = math.pi * i / nv
            for j in range(nu + 1):
                ph = 2.0 * math.pi * j / nu
                n = (math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph))
                m.pos.append(add(c, mul(n, r)))
                m.nrm.append(n)
        w = nu + 1
        for i in range(nv):
            for j in range(nu):
                a, b, cc, d = i * w + j, (i + 1) * w + j, (i + 1) * w + j + 1, i * w + j + 1
                if i != 0:
                    m.smooth_tri(a, b, d)
                if i != nv - 1:
                    m.smooth_tri(b, cc, d)
        return m

    def dome(self, name, material, base_c, a, h, nu=32, nv=16):
        """Spherical cap standing on y = base_c[1]: base radius a, height h (open bottom)."""
        R = (a * a + h * h) / (2.0 * h)
        c = (base_c[0], base_c[1] + h - R, base_c[2])
        thmax = math.acos((R - h) / R)
        m = self.mesh(name, material)
        for i in range(nv + 1):
            th = thmax * i / nv
            for j in range(nu + 1):
                ph = 2.0 * math.pi * j / nu
                n = (math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph))
                m.pos.append(add(c, mul(n, R)))
                m.nrm.append(n)
        w = nu + 1
        for i in range(nv):
            for j in range(nu):
                a0, b, cc, d = i * w + j, (i + 1) * w + j, (i + 1) * w + j + 1, i * w + j + 1
                if i != 0:
                    m.smooth_tri(a0, b, d)
                m.smooth_tri(b, cc, d)
        return m, c, R

    def room(self, W, H, D, mats, window=None):
        """Closed room x in [-W/2, W/2], y in [0, H], z in [-D/2, D/2], normals facing inwards.
        mats: dict floor/ceiling/back/front/left/right -> material name.
        window: (x0, x1, y0, y1) opening in the back wall (z = -D/2)."""
        x0, x1, z0, z1 = -W / 2.0, W / 2.0, -D / 2.0, D / 2.0
        self.rect("floor", mats["floor"], rect_from_bounds(1, 0.0, Y, (x0, 0, z0), (x1, 0, z1)), Y)
        self.rect("ceiling", mats["ceiling"], rect_from_bounds(1, H, NY, (x0, 0, z0), (x1, 0, z1)), NY)
        self.rect("wall_left", mats["left"], rect_from_bounds(0, x0, X, (0, 0, z0), (0, H, z1)), X)
        self.rect("wall_right", mats["right"], rect_from_bounds(0, x1, NX, (0, 0, z0), (0, H, z1)), NX)
        self.rect("wall_front", mats["front"], rect_from_bounds(2, z1, NZ, (x0, 0, 0), (x1, H, 0)), NZ)
        if window is None:
            self.rect("wall_back", mats["back"], rect_from_bounds(2, z0, Z, (x0, 0, 0), (x1, H, 0)), Z)
        else:
            wx0, wx1, wy0, wy1 = window
            m = self.mesh("wall_back", mats["back"])
            for lo, hi in [((x0, 0, 0), (x1, wy0, 0)), ((x0, wy1, 0), (x1, H, 0)),
                           ((x0, wy0, 0), (wx0, wy1, 0)), ((wx1, wy0, 0), (x1, wy1, 0))]:
                m.quad(rect_from_bounds(2, z0, Z, lo, hi), Z)

    def area_light(self, name, L, c, n, u, hu, hv, color=(1.0, 1.0, 1.0), hidden=False):
        """One-sided emissive rectangle (front = n); also registered as a direct-light source."""
        mat = self.emitter(name, L, color)
        corners = rect_corners(c, n, u, hu, hv)
        m = self.mesh(name, name)
        m.quad(corners, n)
        self.sources.append({"name": name, "L": L, "polys": [corners], "mesh": m, "area": 4 * hu * hv})
        return m

    def sphere_light(self, name, L, c, r, nu=32, nv=16):
        self.emitter(name, L)
        m = self.sphere(name, name, c, r, nu, nv)
        polys = [[m.pos[t[0]], m.pos[t[1]], m.pos[t[2]]] for t in m.tri]
        area = sum(0.5 * length(cross(sub(p[1], p[0]), sub(p[2], p[0]))) for p in polys)
        self.sources.append({"name": name, "L": L, "polys": polys, "mesh": m, "area": area,
                             "sphere": (c, r)})
        return m

    def look_at(self, eye, target, yfov_deg, aspect=4.0 / 3.0, name="camera"):
        f = norm(sub(target, eye))
        r = norm(cross(f, Y))
        u = cross(r, f)
        self.camera = {"name": name, "eye": eye, "target": target, "R": (r, u, mul(f, -1.0)),
                       "yfov": math.radians(yfov_deg), "aspect": aspect}

    def diffusor(self, name, pos, n=Y, plain=False, note=""):
        self.diffusors.append({"name": name, "pos": pos, "n": norm(n), "plain": plain, "note": note})

    def on_top(self, name, surface_pt, n=Y, plain=False, note=""):
        """Diffusor 1 mm off a surface point along n."""
        self.diffusor(name, add(surface_pt, mul(norm(n), 0.001)), n, plain, note)


def mat_to_quat(cols):
    """Rotation matrix given by its columns (x, y, z axes) -> quaternion [x, y, z, w]."""
    (m00, m10, m20), (m01, m11, m21), (m02, m12, m22) = cols
    tr = m00 + m11 + m22
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = ((m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s)
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2
        q = (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2
        q = ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2
        q = ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)
    if q[3] < 0:
        q = tuple(-x for x in q)
    return q


def quat_y_to(n):
    """Quaternion rotating +Y onto unit n."""
    d = dot(Y, n)
    if d > 1 - 1e-12:
        return (0.0, 0.0, 0.0, 1.0)
    if d < -1 + 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    ax = norm(cross(Y, n))
    ang = math.acos(max(-1.0, min(1.0, d)))
    s = math.sin(ang / 2)
    return (ax[0] * s, ax[1] * s, ax[2] * s, math.cos(ang / 2))


def quat_rotate(q, v):
    x, y, z, w = q
    u = (x, y, z)
    t = mul(cross(u, v), 2.0)
    return add(add(v, mul(t, w)), cross(u, t))


# --------------------------------------------------------------------------------------------
# serialisation


def to_gltf(sc):
    blob = bytearray()
    views, accessors, meshes, nodes = [], [], [], []

    def push(data, target):
        while len(blob) % 4:
            blob.append(0)
        off = len(blob)
        blob.extend(data)
        views.append({"buffer": 0, "byteOffset": off, "byteLength": len(data), "target": target})
        return len(views) - 1

    for m in sc.meshes:
        pos = [tuple(f32(um(c)) for c in p) for p in m.pos]
        nrm = [tuple(f32(um(c)) for c in n) for n in m.nrm]
        pdata = b"".join(struct.pack("<3f", *p) for p in pos)
        ndata = b"".join(struct.pack("<3f", *n) for n in nrm)
        big = len(pos) >= 65535
        ifmt = "<3I" if big else "<3H"
        idata = b"".join(struct.pack(ifmt, *t) for t in m.tri)
        pv = push(pdata, 34962)
        nv = push(ndata, 34962)
        iv = push(idata, 34963)
        mn = [float("%.9g" % min(p[k] for p in pos)) for k in range(3)]
        mx = [float("%.9g" % max(p[k] for p in pos)) for k in range(3)]
        accessors.append({"bufferView": pv, "componentType": 5126, "count": len(pos), "type": "VEC3",
                          "min": mn, "max": mx})
        accessors.append({"bufferView": nv, "componentType": 5126, "count": len(nrm), "type": "VEC3"})
        accessors.append({"bufferView": iv, "componentType": 5125 if big else 5123,
                          "count": 3 * len(m.tri), "type": "SCALAR"})
        a = len(accessors)
        meshes.append({"name": m.name, "primitives": [{
            "attributes": {"POSITION": a - 3, "NORMAL": a - 2}, "indices": a - 1,
            "material": m.material, "mode": 4}]})
        nodes.append({"name": m.name, "mesh": len(meshes) - 1})
    while len(blob) % 4:
        blob.append(0)

    cam = sc.camera
    q = mat_to_quat(cam["R"])
    nodes.append({"name": cam["name"], "camera": 0, "translation": [f6(c) for c in cam["eye"]],
                  "rotation": [f6(c) for c in q]})
    for d in sc.diffusors:
        node = {"name": d["name"], "translation": [f6(c) for c in d["pos"]]}
        qd = quat_y_to(d["n"])
        if qd != (0.0, 0.0, 0.0, 1.0):
            node["rotation"] = [f6(c) for c in qd]
        if d["plain"]:
            node["extras"] = {"diffusor": True}
        else:
            node["extras"] = {"diffusor": {"name": d["name"], "normal": [f6(c) for c in d["n"]]}}
        nodes.append(node)

    scene0 = {"name": sc.name, "nodes": list(range(len(nodes)))}
    if sc.sky is not None:
        scene0["extras"] = {"tonemeter": {"sky_luminance_cd_m2": f6(sc.sky[0]),
                                          "sky_color": [f6(c) for c in sc.sky[1]]}}
    doc = {
        "asset": {"version": "2.0", "generator": "tonemeter scripts/make_scenes.py",
                  "extras": {"title": sc.title, "units": "metres; emission cd/m^2 per linear Rec.709 channel"}},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [scene0],
        "nodes": nodes,
        "meshes": meshes,
        "materials": sc.materials,
        "cameras": [{"name": cam["name"], "type": "perspective", "perspective": {
            "aspectRatio": f6(cam["aspect"]), "yfov": f6(cam["yfov"]), "znear": 0.01, "zfar": 100.0}}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
    }
    return (json.dumps(doc, sort_keys=True, indent=1) + "\n").encode()


# --------------------------------------------------------------------------------------------
# parsing + validation (works on the written file, not on the builder's objects)


class Fail(Exception):
    pass


def need(cond, msg):
    if not cond:
        raise Fail(msg)


def parse_gltf(data):
    doc = json.loads(data)
    need(doc["asset"]["version"] == "2.0", "asset.version")
    need(len(doc["buffers"]) == 1, "one buffer")
    uri = doc["buffers"][0]["uri"]
    pre = "data:application/octet-stream;base64,"
    need(uri.startswith(pre), "data URI")
    blob = base64.b64decode(uri[len(pre):])
    need(len(blob) == doc["buffers"][0]["byteLength"], "buffer byteLength")
    sizes = {5126: 4, 5123: 2, 5125: 4}
    ncomp = {"SCALAR": 1, "VEC3": 3}
    fmt = {5126: "f", 5123: "H", 5125: "I"}
    for v in doc["bufferViews"]:
        need(v["byteOffset"] % 4 == 0 and v["byteOffset"] + v["byteLength"] <= len(blob), "bufferView range")

    def read(ai):
        a = doc["accessors"][ai]
        v = doc["bufferViews"][a["bufferView"]]
        k = ncomp[a["type"]]
        n = a["count"] * k
        need(n * sizes[a["componentType"]] == v["byteLength"], "accessor %d size vs bufferView" % ai)
        vals = struct.unpack_from("<%d%s" % (n, fmt[a["componentType"]]), blob, v["byteOffset"])
        if k == 1:
            return list(vals), a
        return [tuple(vals[i:i + 3]) for i in range(0, n, 3)], a

    mats = doc["materials"]
    meshes = []
    for ni, node in enumerate(doc["nodes"]):
        if "mesh" not in node:
            continue
        need("translation" not in node and "rotation" not in node and "scale" not in node
             and "matrix" not in node, "mesh nodes carry no transform")
        for prim in doc["meshes"][node["mesh"]]["primitives"]:
            need(prim.get("mode", 4) == 4, "triangles")
            pos, pa = read(prim["attributes"]["POSITION"])
            nrm, na = read(prim["attributes"]["NORMAL"])
            idx, ia = read(prim["indices"])
            need(pa["count"] == na["count"], "NORMAL count")
            need(ia["count"] % 3 == 0, "index count multiple of 3")
            need(max(idx) < len(pos), "indices in range")
            for k in range(3):
                # min/max are written with 9 significant digits: they round to the float32 data exactly
                need(f32(pa["min"][k]) == min(p[k] for p in pos), "POSITION min")
                need(f32(pa["max"][k]) == max(p[k] for p in pos), "POSITION max")
            for n in nrm:
                need(abs(length(n) - 1) < 1e-5, "unit normals")
            mat = mats[prim["material"]]
            ext = mat.get("extensions", {}).get("KHR_materials_emissive_strength", {})
            ef = mat.get("emissiveFactor", [0, 0, 0])
            L = [c * ext.get("emissiveStrength", 1.0) for c in ef]
            tris = [(idx[i], idx[i + 1], idx[i + 2]) for i in range(0, len(idx), 3)]
            meshes.append({"name": node.get("name", "?"), "pos": pos, "nrm": nrm, "tris": tris, "mat": mat,
                           "emission": L, "emissive": max(L) > 0, "double": mat.get("doubleSided", False)})
    for m in meshes:
        tp = []
        for t in m["tris"]:
            p0, p1, p2 = (m["pos"][i] for i in t)
            e1, e2 = sub(p1, p0), sub(p2, p0)
            g = cross(e1, e2)
            need(length(g) > 1e-10, "degenerate triangle in %s" % m["name"])
            tp.append((p0, e1, e2, norm(g)))
            nav = norm(add(add(m["nrm"][t[0]], m["nrm"][t[1]]), m["nrm"][t[2]]))
            need(dot(norm(g), nav) > 0.9, "winding vs NORMAL in %s" % m["name"])
        m["tp"] = tp
        m["lo"] = tuple(min(p[k] for p in m["pos"]) - 1e-6 for k in range(3))
        m["hi"] = tuple(max(p[k] for p in m["pos"]) + 1e-6 for k in range(3))
        m["closed"] = is_closed(m)
    return doc, meshes


def is_closed(m):
    key = {}
    verts = []
    for p in m["pos"]:
        k = tuple(round(c, 5) for c in p)
        if k not in key:
            key[k] = len(key)
        verts.append(key[k])
    edges = {}
    for t in m["tris"]:
        a, b, c = (verts[i] for i in t)
        for e in ((a, b), (b, c), (c, a)):
            if e[0] == e[1]:
                continue
            k = (min(e), max(e))
            edges[k] = edges.get(k, 0) + 1
    return bool(edges) and all(v == 2 for v in edges.values())


def ray_aabb(o, inv, lo, hi, tmax):
    t0, t1 = 0.0, tmax
    for k in range(3):
        a = (lo[k] - o[k]) * inv[k]
        b = (hi[k] - o[k]) * inv[k]
        if a > b:
            a, b = b, a
        t0 = max(t0, a)
        t1 = min(t1, b)
        if t0 > t1:
            return False
    return True


def intersect(meshes, o, d, tmax=1e30, skip=None, all_hits=False):
    """Nearest hit (t, mesh, tri index) of ray o + t d, t in (1e-7, tmax); or all hits (t > 1e-7)."""
    inv = tuple(1.0 / c if abs(c) > 1e-15 else 1e30 for c in d)
    best_t, best_m, best_i = tmax, None, None
    hits = []
    ox, oy, oz = o
    dx, dy, dz = d
    for m in meshes:
        if m is skip or not ray_aabb(o, inv, m["lo"], m["hi"], best_t if not all_hits else 1e30):
            continue
        for ti, (p0, e1, e2, g) in enumerate(m["tp"]):
            e1x, e1y, e1z = e1
            e2x, e2y, e2z = e2
            px, py, pz = dy * e2z - dz * e2y, dz * e2x - dx * e2z, dx * e2y - dy * e2x
            det = e1x * px + e1y * py + e1z * pz
            if -1e-14 < det < 1e-14:
                continue
            idt = 1.0 / det
            tx, ty, tz = ox - p0[0], oy - p0[1], oz - p0[2]
            u = (tx * px + ty * py + tz * pz) * idt
            if u < 0.0 or u > 1.0:
                continue
            qx, qy, qz = ty * e1z - tz * e1y, tz * e1x - tx * e1z, tx * e1y - ty * e1x
            v = (dx * qx + dy * qy + dz * qz) * idt
            if v < 0.0 or u + v > 1.0:
                continue
            t = (e2x * qx + e2y * qy + e2z * qz) * idt
            if all_hits:
                if t > 1e-7:
                    hits.append((t, m, ti))
            elif 1e-7 < t < best_t:
                best_t, best_m, best_i = t, m, ti
    return hits if all_hits else (best_t, best_m, best_i)


def closest_on_tri(p, a, b, c):
    """Ericson, Real-Time Collision Detection 5.1.5."""
    ab, ac, ap = sub(b, a), sub(c, a), sub(p, a)
    d1, d2 = dot(ab, ap), dot(ac, ap)
    if d1 <= 0 and d2 <= 0:
        return a
    bp = sub(p, b)
    d3, d4 = dot(ab, bp), dot(ac, bp)
    if d3 >= 0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        return add(a, mul(ab, d1 / (d1 - d3)))
    cp = sub(p, c)
    d5, d6 = dot(ab, cp), dot(ac, cp)
    if d6 >= 0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        return add(a, mul(ac, d2 / (d2 - d6)))
    va = d3 * d6 - d5 * d4
    if va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        return add(b, mul(sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6))))
    den = 1.0 / (va + vb + vc)
    return add(a, add(mul(ab, vb * den), mul(ac, vc * den)))


def camera_of(doc):
    need(len(doc["cameras"]) == 1, "exactly one camera")
    cn = [n for n in doc["nodes"] if "camera" in n]
    need(len(cn) == 1, "exactly one camera node")
    node = cn[0]
    q = node["rotation"]
    per = doc["cameras"][0]["perspective"]
    return {"eye": tuple(node["translation"]), "right": quat_rotate(q, X), "up": quat_rotate(q, Y),
            "fwd": mul(quat_rotate(q, Z), -1.0), "yfov": per["yfov"], "aspect": per["aspectRatio"]}


def camera_ray(cam, sx, sy):
    """sx, sy in [0,1] (left->right, top->bottom)."""
    th = math.tan(cam["yfov"] / 2)
    tw = th * cam["aspect"]
    d = add(cam["fwd"], add(mul(cam["right"], (2 * sx - 1) * tw), mul(cam["up"], (1 - 2 * sy) * th)))
    return norm(d)


def validate(name, data, sc):
    doc, meshes = parse_gltf(data)
    need("KHR_materials_emissive_strength" in doc["extensionsUsed"], "extensionsUsed")
    need("extensionsRequired" not in doc, "no extensionsRequired")
    cam = camera_of(doc)
    need(abs(length(cam["fwd"]) - 1) < 1e-4, "camera rotation unit")
    emitters = [m for m in meshes if m["emissive"]]
    need(emitters, "at least one emitter")
    for m in meshes:
        mat = m["mat"]
        if m["emissive"]:
            need(mat["pbrMetallicRoughness"]["baseColorFactor"][:3] == [0.0, 0.0, 0.0], "emitter black base")
            need(max(mat["emissiveFactor"]) <= 1.0, "emissiveFactor <= 1")
    ntri = sum(len(m["tris"]) for m in meshes)
    need(ntri <= 6000, "small scene")
    # emitters: winding against the builder's intended normal
    for s in sc.sources:
        if s["mesh"] is None:
            continue  # an aperture (backlit-room's window), not a mesh
        fm = [m for m in meshes if m["name"] == s["mesh"].name]
        need(len(fm) == 1, "source mesh %s" % s["name"])
        if "sphere" in s:
            c, r = s["sphere"]
            for p0, e1, e2, g in fm[0]["tp"]:
                cen = add(p0, mul(add(e1, e2), 1 / 3))
                need(dot(g, norm(sub(cen, c))) > 0.9, "sphere emitter faces outwards")
        else:
            want = s["mesh"].nrm[0]
            for p0, e1, e2, g in fm[0]["tp"]:
                need(dot(g, want) > 0.999, "emitter %s winding" % s["name"])
    # diffusors
    dn = [n for n in doc["nodes"] if "extras" in n and "diffusor" in n["extras"]]
    need(3 <= len(dn) <= 9, "3-9 diffusors (%d)" % len(dn))
    report = []
    for node in dn:
        need("mesh" not in node and "camera" not in node, "diffusor node is a bare node")
        ex = node["extras"]["diffusor"]
        q = node.get("rotation", [0.0, 0.0, 0.0, 1.0])
        ny = quat_rotate(q, Y)
        if ex is True:
            n, dname = norm(ny), node["name"]
        else:
            n, dname = norm(tuple(ex["normal"])), ex["name"]
            need(dot(n, ny) > 0.9999, "diffusor %s rotation agrees with normal" % dname)
        p = tuple(node["translation"])
        best = (1e9, None, None)
        for m in meshes:
            for ti, (p0, e1, e2, g) in enumerate(m["tp"]):
                cp = closest_on_tri(p, p0, add(p0, e1), add(p0, e2))
                dd = length(sub(p, cp))
                if dd < best[0]:
                    best = (dd, m, ti)
        dist, bm, bti = best
        if dist < 0.0015:
            need(abs(dist - 0.001) < 0.0002, "diffusor %s is %.4f m off %s (want 1 mm)" % (dname, dist, bm["name"]))
            g = bm["tp"][bti][3]
            need(dot(g, n) > 0.98, "diffusor %s normal vs surface %s" % (dname, bm["name"]))
            need(not bm["emissive"], "diffusor %s on an emitter" % dname)
            where = "1 mm off %s" % bm["name"]
        else:
            need(dist > 0.01, "diffusor %s: %.4f m from %s: neither 1 mm off nor free air" % (dname, dist, bm["name"]))
            where = "free air (%.3f m from %s)" % (dist, bm["name"])
        for m in meshes:
            if m["closed"]:
                hits = intersect([m], p, norm((0.3, 0.91, 0.27)), all_hits=True)
                need(len(hits) % 2 == 0, "diffusor %s inside closed mesh %s" % (dname, m["name"]))
        report.append((dname, p, n, where))
    # what the camera sees (coarse 40x30 grid): emitter pixels, missed rays
    W, H = 40, 30
    em = miss = 0
    for j in range(H):
        for i in range(W):
            d = camera_ray(cam, (i + 0.5) / W, (j + 0.5) / H)
            t, m, ti = intersect(meshes, cam["eye"], d)
            if m is None:
                miss += 1
            elif m["emissive"] and (m["double"] or dot(m["tp"][ti][3], d) < 0):
                em += 1
    if not sc.expect_emitter_visible:
        need(em == 0, "%s: an emitter is visible to the camera (%d/%d)" % (name, em, W * H))
    else:
        need(em > 0, "%s: the emitter should be visible" % name)
    need(miss <= (W * H) // 20 or sc.sky is not None, "%s: %d/%d camera rays miss everything" % (name, miss, W * H))
    if getattr(sc, "exterior", None):
        # every ray from the camera or a diffusor through the window must end on the exterior box
        wpoly = [x for x in sc.sources if x["mesh"] is None][0]["polys"][0]
        for o in [cam["eye"]] + [r[1] for r in report]:
            for sub_q in subdivide_quad(wpoly, 5):
                c = mul(add(add(sub_q[0], sub_q[1]), add(sub_q[2], sub_q[3])), 0.25)
                t, m, ti = intersect(meshes, o, norm(sub(c, o)))
                tw = length(sub(c, o))
                need(m is not None and (t < tw or m["name"] == "exterior"),
                     "ray through the window does not reach the exterior")
    cover = {}
    for wname in sc.watch:
        cover[wname] = pixel_cover(cam, meshes, wname, sc.watch[wname])
    return doc, meshes, report, {"emitter_frac": em / (W * H), "miss_frac": miss / (W * H), "triangles": ntri,
                                 "cover": cover}


def project(cam, p):
    d = sub(p, cam["eye"])
    z = dot(d, cam["fwd"])
    if z <= 0:
        return None
    th = math.tan(cam["yfov"] / 2)
    tw = th * cam["aspect"]
    return ((dot(d, cam["right"]) / z / tw + 1) / 2, (1 - dot(d, cam["up"]) / z / th) / 2)


def pixel_cover(cam, meshes, wname, want, W=160, H=120):
    """Pixels (at W x H, one ray through each pixel centre) whose first hit is mesh wname; checked
    against want = (min, max)."""
    m = [x for x in meshes if x["name"] == wname][0]
    pts = [project(cam, (x, y, z)) for x in (m["lo"][0], m["hi"][0]) for y in (m["lo"][1], m["hi"][1])
           for z in (m["lo"][2], m["hi"][2])]
    need(all(q is not None for q in pts), "%s in front of the camera" % wname)
    i0 = max(0, int(min(q[0] for q in pts) * W) - 1)
    i1 = min(W, int(max(q[0] for q in pts) * W) + 2)
    j0 = max(0, int(min(q[1] for q in pts) * H) - 1)
    j1 = min(H, int(max(q[1] for q in pts) * H) + 2)
    n = 0
    for j in range(j0, j1):
        for i in range(i0, i1):
            t, hm, ti = intersect(meshes, cam["eye"], camera_ray(cam, (i + 0.5) / W, (j + 0.5) / H))
            if hm is m:
                n += 1
    need(want[0] <= n <= want[1], "%s covers %d pixels at %dx%d, want %s" % (wname, n, W, H, want))
    return n


# --------------------------------------------------------------------------------------------
# expected direct illuminance (exact for the polygons, plus shadow rays for visibility)


def clip_poly(poly, p, n):
    """Keep the part of poly with n.(x - p) >= 0 (Sutherland-Hodgman)."""
    out = []
    k = len(poly)
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        da, db = dot(n, sub(a, p)), dot(n, sub(b, p))
        if da >= 0:
            out.append(a)
        if (da >= 0) != (db >= 0):
            t = da / (da - db)
            out.append(add(a, mul(sub(b, a), t)))
    return out


def poly_irradiance(p, n, poly, L):
    """Illuminance at p (normal n) from a planar Lambertian polygon of luminance L, unoccluded
    (Lambert's contour integral: E = L/2 sum_i theta_i (n . gamma_i))."""
    poly = clip_poly(poly, p, n)
    if len(poly) < 3:
        return 0.0
    us = [norm(sub(v, p)) for v in poly]
    s = 0.0
    for i in range(len(us)):
        a, b = us[i], us[(i + 1) % len(us)]
        c = cross(a, b)
        cl = length(c)
        if cl < 1e-15:
            continue
        th = math.atan2(cl, dot(a, b))
        s += th * dot(n, c) / cl
    return abs(0.5 * L * s)


def corner_formula(a, b, h, L):
    """E under the corner of an a x b rectangle parallel to the receiver at height h (textbook)."""
    x, y = a / h, b / h
    F = (x / math.sqrt(1 + x * x) * math.atan(y / math.sqrt(1 + x * x))
         + y / math.sqrt(1 + y * y) * math.atan(x / math.sqrt(1 + y * y))) / (2 * math.pi)
    return math.pi * L * F


def self_test():
    for a, b, h in [(0.7, 0.5, 2.0), (3.0, 1.0, 0.4), (0.1, 0.1, 5.0)]:
        poly = [(0, h, 0), (0, h, b), (a, h, b), (a, h, 0)]
        e1 = poly_irradiance((0, 0, 0), Y, poly, 1000.0)
        e2 = corner_formula(a, b, h, 1000.0)
        need(abs(e1 - e2) < 1e-9 * e2 + 1e-12, "polygon formula self-test %g %g" % (e1, e2))
    # sphere: E = L pi r^2 / d^2 for a fine tessellation
    sc = Scene("t", "t")
    sc.sphere_light("s", 1000.0, (0, 2, 0), 0.1, 96, 48)
    e = sum(poly_irradiance((0, 0, 0), Y, pl, 1000.0) for pl in sc.sources[0]["polys"]
            if dot(norm(cross(sub(pl[1], pl[0]), sub(pl[2], pl[0]))), sub((0, 0, 0), pl[0])) > 0)
    ref = 1000.0 * math.pi * 0.01 / 4.0
    need(abs(e / ref - 1) < 0.002, "sphere self-test %g %g" % (e, ref))


def subdivide_quad(q, k):
    out = []
    for i in range(k):
        for j in range(k):
            def P(s, t):
                a = add(q[0], mul(sub(q[1], q[0]), s))
                b = add(q[3], mul(sub(q[2], q[3]), s))
                return add(a, mul(sub(b, a), t))
            s0, s1, t0, t1 = i / k, (i + 1) / k, j / k, (j + 1) / k
            out.append([P(s0, t0), P(s1, t0), P(s1, t1), P(s0, t1)])
    return out


def direct_lux(sc, meshes, p, n):
    """Per source: (unoccluded lux, lux with shadow rays). Polygons facing away are skipped
    (one-sided emitters)."""
    res = []
    for s in sc.sources:
        own = [m for m in meshes if s.get("mesh") is not None and m["name"] == s["mesh"].name]
        skip = own[0] if own else None
        tot = vis = 0.0
        polys = s["polys"]
        if len(polys) == 1 and len(polys[0]) == 4:
            polys = subdivide_quad(polys[0], 6)
        for pl in polys:
            g = cross(sub(pl[1], pl[0]), sub(pl[2], pl[0]))
            if dot(g, sub(p, pl[0])) <= 0:
                continue
            e = poly_irradiance(p, n, pl, s["L"])
            if e <= 0:
                continue
            tot += e
            cen = mul(pl[0], 0.0)
            for v in pl:
                cen = add(cen, mul(v, 1.0 / len(pl)))
            d = sub(cen, p)
            dl = length(d)
            t, m, ti = intersect(meshes, p, mul(d, 1.0 / dl), dl * (1 - 1e-5), skip=skip)
            if m is None:
                vis += e
        res.append((s["name"], tot, vis))
    return res


def indirect_estimate(sc, meshes):
    """Integrating-sphere estimate for a closed room: E_ind ~ rho Phi / (A (1 - rho)), rho the
    area-weighted luminance albedo of all non-emitting surfaces, Phi = sum pi L A of the sources."""
    A = rA = 0.0
    for m in meshes:
        if m["emissive"]:
            continue
        rho = lum(m["mat"]["pbrMetallicRoughness"]["baseColorFactor"][:3])
        if m["mat"]["pbrMetallicRoughness"]["metallicFactor"] > 0.5:
            rho = lum(m["mat"]["pbrMetallicRoughness"]["baseColorFactor"][:3])
        for p0, e1, e2, g in m["tp"]:
            a = 0.5 * length(cross(e1, e2))
            A += a
            rA += rho * a
    rho = rA / A
    phi = sum(math.pi * s["L"] * s["area"] for s in sc.sources)
    return rho * phi / (A * (1 - rho)), rho, phi, A


# --------------------------------------------------------------------------------------------
# the scenes

WHITE = (0.75, 0.75, 0.75)
GREY = (0.5, 0.5, 0.5)
CB_RED = (0.63, 0.065, 0.05)
CB_GREEN = (0.14, 0.45, 0.091)

ROOM_W, ROOM_H, ROOM_D = 3.0, 2.5, 4.0


def std_camera(sc, yfov=46.0, target_y=0.3):
    sc.look_at((0.0, 1.3, 1.9), (0.0, target_y, -2.0), yfov)


def room_mats(sc, floor, ceiling, walls, left=None, right=None):
    sc.matte("floor", floor)
    sc.matte("ceiling", ceiling)
    sc.matte("walls", walls)
    ln = rn = "walls"
    if left is not None:
        sc.matte("wall_left", left)
        ln = "wall_left"
    if right is not None:
        sc.matte("wall_right", right)
        rn = "wall_right"
    return {"floor": "floor", "ceiling": "ceiling", "back": "walls", "front": "walls", "left": ln, "right": rn}


def scene_default():
    sc = Scene("default", "tonemeter default scene: a small furnished Cornell-like room")
    mats = room_mats(sc, GREY, WHITE, WHITE, CB_RED, CB_GREEN)
    sc.room(ROOM_W, ROOM_H, ROOM_D, mats)
    sc.area_light("ceiling_light", 4000.0, (0.0, ROOM_H - 0.01, -0.9), NY, X, 0.35, 0.35)
    sc.matte("box_white", WHITE)
    sc.matte("sphere_blue", (0.1, 0.2, 0.6))
    sc.matte("sphere_glossy", (0.95, 0.93, 0.88), metallic=1.0, roughness=0.2)
    sc.box("tall_box", "box_white", -0.7, -1.35, 0.6, 0.6, 0.0, 1.2, math.radians(20))
    sc.box("short_box", "box_white", 0.65, -0.85, 0.6, 0.6, 0.0, 0.6, math.radians(-18))
    sc.sphere("matte_sphere", "sphere_blue", (-0.25, 0.3, -0.35), 0.3)
    sc.sphere("glossy_sphere", "sphere_glossy", (0.65, 0.85, -0.85), 0.25)
    sc.on_top("floor_centre", (0.0, 0.0, -0.9), note="floor straight under the light")
    sc.on_top("floor_front", (0.4, 0.0, 0.1), plain=True, note="floor in front of the objects")
    sc.on_top("tall_box_top", (-0.7, 1.2, -1.35), note="top face of the tall box")
    sc.on_top("short_box_top", add((0.65, 0.6, -0.85), rot_y((-0.21, 0.0, 0.21), math.radians(-18))),
              note="top face of the short box, front-left corner, beside the glossy sphere")
    sc.on_top("matte_sphere_top", (-0.25, 0.6, -0.35), note="top of the matte sphere")
    std_camera(sc)
    sc.claims = "The project's default scene (README image, CI render). Not tied to one survey claim."
    sc.description = ("Closed room 3 m wide (x -1.5..1.5), 2.5 m high, 4 m deep (z -2..2). Left wall red, "
                      "right wall green (Cornell-box albedos), back/front walls and ceiling white, floor grey. "
                      "A tall and a short white box (rotated +20 and -18 degrees), a matte blue sphere (r 0.3 m) "
                      "on the floor and a glossy metal sphere (r 0.25 m, metallic 1, roughness 0.2) on the short "
                      "box. One 0.7 m x 0.7 m ceiling light, 1 cm below the ceiling, facing down, not in view.")
    return sc


def scene_backlit():
    sc = Scene("backlit-room", "Back-lit room: a window onto a bright exterior (survey colour plate 1)")
    mats = room_mats(sc, GREY, GREY, GREY)
    win = (-0.9, 0.9, 0.8, 2.0)
    sc.room(ROOM_W, ROOM_H, ROOM_D, mats, window=win)
    Lx = 8000.0
    z0 = -ROOM_D / 2
    # exterior: an emissive box behind the back wall, open towards the window, all faces 8000 cd/m2
    sc.emitter("exterior", Lx)
    ext = sc.mesh("exterior", "exterior")
    zb, zf = z0 - 2.0, z0 - 0.001
    ex0, ex1, ey0, ey1 = -2.0, 2.0, -1.0, 3.5
    ext.quad(rect_from_bounds(2, zb, Z, (ex0, ey0, 0), (ex1, ey1, 0)), Z)
    ext.quad(rect_from_bounds(0, ex0, X, (0, ey0, zb), (0, ey1, zf)), X)
    ext.quad(rect_from_bounds(0, ex1, NX, (0, ey0, zb), (0, ey1, zf)), NX)
    ext.quad(rect_from_bounds(1, ey0, Y, (ex0, 0, zb), (ex1, 0, zf)), Y)
    ext.quad(rect_from_bounds(1, ey1, NY, (ex0, 0, zb), (ex1, 0, zf)), NY)
    # the window aperture acts as a Lambertian emitter of Lx (what every interior point sees through it)
    wpoly = rect_from_bounds(2, z0, Z, (win[0], win[2], 0), (win[1], win[3], 0))
    sc.sources.append({"name": "window (exterior seen through it)", "L": Lx, "polys": [wpoly], "mesh": None,
                       "area": (win[1] - win[0]) * (win[3] - win[2])})
    sc.area_light("interior_light", 50.0, (0.0, ROOM_H - 0.01, 1.2), NY, X, 0.25, 0.25)
    sc.matte("table", (0.45, 0.3, 0.18))
    sc.matte("person", (0.7, 0.5, 0.4))
    sc.box("table", "table", 0.0, -1.0, 1.2, 0.7, 0.0, 0.75)
    sc.sphere("person_head", "person", (0.0, 1.05, -0.85), 0.3)
    sc.on_top("floor_window_left", (-1.0, 0.0, -1.6), note="floor in the window light, left of the table")
    sc.on_top("floor_window_right", (1.1, 0.0, -1.6), note="floor in the window light, right of the table")
    sc.on_top("floor_front", (0.6, 0.0, 1.0), plain=True,
              note="floor near the camera, partly in the table's shadow")
    sc.on_top("table_top", (-0.4, 0.75, -1.0), note="table top, beside the sphere")
    sc.on_top("head_top", (0.0, 1.35, -0.85), note="top of the sphere ('person in front of the window')")
    sc.on_top("head_front", (0.0, 1.05, -0.85 + 0.3), n=Z, note="front of the sphere, facing the camera (+Z)")
    std_camera(sc, target_y=0.75)
    sc.expect_emitter_visible = True
    sc.exterior = Lx
    sc.claims = ("Colour plate 1 / survey section 4: max-to-1 and mean value mapping give unacceptable "
                 "back-lit images; Schlick shows inside and outside at once (unnaturally); minimum information "
                 "loss picks the window or the room. Measured by tests/it/survey_claims.rs, backlit_interior_readable.")
    sc.description = ("Same room as `default` (3 x 2.5 x 4 m), all walls, floor and ceiling grey 0.5, with a "
                      "window opening 1.8 m x 1.2 m (x -0.9..0.9, y 0.8..2.0) in the back wall (z = -2). Behind it "
                      "an emissive 'exterior' box (x -2..2, y -1..3.5, z -4..-2.001; five faces facing the window, "
                      "one-sided) so every ray through the window sees 8000 cd/m2: the window is a Lambertian "
                      "source of 8000 cd/m2 for the room. A dim 0.5 m x 0.5 m interior ceiling light near the "
                      "camera (50 cd/m2, not in view). A brown table (0.45, 0.3, 0.18) and a skin-coloured sphere "
                      "(0.7, 0.5, 0.4; r 0.3 m) on it, seen against the window.")
    return sc


def scene_red_ball():
    sc = Scene("red-ball", "Glossy red ball with a strong highlight (survey colour plate 2)")
    bright = (0.8, 0.8, 0.8)
    mats = room_mats(sc, (0.6, 0.6, 0.6), bright, bright)
    sc.room(ROOM_W, ROOM_H, ROOM_D, mats)
    sc.area_light("small_light", 100000.0, (0.0, ROOM_H - 0.01, -0.3), NY, X, 0.1, 0.1)
    sc.matte("red_glossy", (0.8, 0.03, 0.03), metallic=0.0, roughness=0.15)
    sc.matte("table", (0.45, 0.3, 0.18))
    sc.box("table", "table", 0.0, -1.0, 1.2, 0.7, 0.0, 0.75)
    sc.sphere("red_ball", "red_glossy", (0.0, 1.1, -1.0), 0.35)
    sc.on_top("floor_middle", (0.0, 0.0, -0.3), note="floor straight under the light")
    sc.on_top("floor_front", (0.6, 0.0, 1.0), note="floor near the camera")
    sc.on_top("table_top", (-0.45, 0.75, -0.85), note="table top, beside the ball")
    sc.on_top("ball_top", (0.0, 1.45, -1.0), note="top of the red ball")
    std_camera(sc)
    sc.claims = ("Colour plate 2: the room of plate 1 without the window, brighter walls; a high-intensity "
                 "highlight on the red ball makes Schlick's mapping look unnatural (p is driven by the "
                 "highlight).")
    sc.description = ("Same 3 x 2.5 x 4 m room, no window; walls and ceiling 0.8, floor 0.6. A table (as in "
                      "backlit-room) with a glossy red ball (base colour (0.8, 0.03, 0.03), metallic 0, roughness "
                      "0.15, r 0.35 m). One small 0.2 m x 0.2 m ceiling light of 100 000 cd/m2, not in view, "
                      "in front of and above the ball so the camera sees its reflection as a strong highlight.")
    return sc


PLATE3_OBJECTS = [  # name, albedo
    ("red", (0.70, 0.08, 0.06)),
    ("green", (0.10, 0.50, 0.12)),
    ("blue", (0.08, 0.15, 0.65)),
    ("yellow", (0.80, 0.62, 0.08)),
]


def scene_plate3(wall, variant, blackbox=False):
    name = "plate3-" + variant + ("-blackbox" if blackbox else "")
    sc = Scene(name, "Colour plate 3 (%s walls, albedo %g)%s" % (variant, wall, " plus a small black box" if blackbox else ""))
    w = (wall, wall, wall)
    mats = {"floor": "walls", "ceiling": "walls", "back": "walls", "front": "walls", "left": "walls", "right": "walls"}
    sc.matte("walls", w)
    sc.room(ROOM_W, ROOM_H, ROOM_D, mats)
    sc.area_light("ceiling_light", 3000.0, (0.0, ROOM_H - 0.01, -0.7), NY, X, 0.4, 0.4)
    for n, a in PLATE3_OBJECTS:
        sc.matte(n, a)
    # objects: two boxes, two spheres
    sc.box("red_box", "red", -0.95, -1.15, 0.45, 0.45, 0.0, 0.6, math.radians(15))
    sc.sphere("green_sphere", "green", (-0.35, 0.25, -1.3), 0.25)
    sc.box("blue_box", "blue", 0.3, -1.35, 0.4, 0.4, 0.0, 0.4, math.radians(-10))
    sc.sphere("yellow_sphere", "yellow", (0.9, 0.3, -1.05), 0.3)
    # colour bar: four thin patches (2 mm high) in a row on the floor, directly under the light
    pw, pd, gap = 0.3, 0.3, 0.04
    x0 = -(4 * pw + 3 * gap) / 2 + pw / 2
    for i, (n, a) in enumerate(PLATE3_OBJECTS):
        sc.box("bar_" + n, n, x0 + i * (pw + gap), -0.45, pw, pd, 0.0, 0.002)
    if blackbox:
        # A glTF dielectric (metallic 0) always keeps a 4 % specular coat, so "albedo 0.01"
        # would still reflect several per cent of the room: the black box is a black metal
        # (metallic 1, F0 = base colour 0.005), about 0.5 % reflectance in all.
        sc.matte("black", (0.005, 0.005, 0.005), metallic=1.0)
        sc.box("black_box", "black", 0.45, -0.05, 0.06, 0.06, 0.0, 0.06, math.radians(30))
        sc.watch["black_box"] = (3, 30)
    sc.on_top("floor_centre", (0.0, 0.0, -0.7), note="floor straight under the light, behind the colour bar")
    sc.on_top("floor_left", (-0.5, 0.0, -0.1), note="floor left of the light")
    sc.on_top("floor_right", (0.9, 0.0, -0.45), note="floor right of the colour bar")
    sc.on_top("red_box_top", (-0.95, 0.6, -1.15), note="top face of the red box")
    sc.on_top("blue_box_top", (0.3, 0.4, -1.35), plain=True, note="top face of the blue box")
    sc.on_top("green_sphere_top", (-0.35, 0.5, -1.3), note="top of the green sphere")
    sc.on_top("yellow_sphere_top", (0.9, 0.6, -1.05), note="top of the yellow sphere")
    std_camera(sc)
    sc.claims = ("Colour plate 3: two renders differing only in wall colour; incident light metering "
                 "reproduces the originally selected object colours (the colour bar) in both; Schlick works "
                 "until a small black box is added to the bright scene (p explodes); the mean-based methods "
                 "hardly change with the box.")
    sc.description = ("Same 3 x 2.5 x 4 m room; walls, floor and ceiling all albedo %g. One 0.8 m x 0.8 m ceiling "
                      "light of 3000 cd/m2 facing down (not in view). Objects: red box 0.45 x 0.45 x 0.6 m, green "
                      "sphere r 0.25, blue box 0.4 x 0.4 x 0.4 m, yellow sphere r 0.3. Colour bar: four 0.30 x 0.30 m "
                      "patches, 2 mm high, of exactly the object colours, in a row at z = -0.45 under the light "
                      "(left to right red, green, blue, yellow)." % wall)
    if blackbox:
        sc.description += (" Plus one black box (a black metal, reflectance 0.005: a glTF dielectric keeps a 4 %% specular coat, so it could not be black), 6 cm cube, on the floor at (0.45, -0.05), "
                           "covering a few pixels at 160 x 120.")
    return sc


def scene_tr(variant, L):
    sc = Scene(variant, "Tumblin-Rushmeier example room lit by a %s (%g cd/m2)" % (variant, L))
    mats = room_mats(sc, (0.5, 0.45, 0.4), (0.8, 0.8, 0.8), (0.7, 0.68, 0.62))
    sc.room(ROOM_W, ROOM_H, ROOM_D, mats)
    sc.area_light("luminaire", L, (0.0, ROOM_H - 0.01, -0.7), NY, X, 0.3, 0.3)
    sc.matte("box", (0.6, 0.6, 0.6))
    sc.matte("sphere", (0.55, 0.3, 0.2))
    sc.box("box", "box", -0.6, -1.1, 0.6, 0.6, 0.0, 0.7, math.radians(25))
    sc.sphere("sphere", "sphere", (0.55, 0.35, -0.9), 0.35)
    sc.on_top("floor_centre", (0.0, 0.0, -0.4), note="floor in front of the objects, near the light")
    sc.on_top("floor_front", (-0.4, 0.0, 0.6), note="floor near the camera")
    sc.on_top("box_top", (-0.6, 0.7, -1.1), note="top face of the box")
    sc.on_top("sphere_top", (0.55, 0.7, -0.9), note="top of the sphere")
    std_camera(sc)
    sc.claims = ("Survey section 3.3 (Tumblin-Rushmeier): the same room lit by a firefly (3.18e-4 cd/m2) or "
                 "a searchlight (3.18e6 cd/m2) must look different; linear and mean-value operators give "
                 "the same image for both. Measured by tests/it/survey_claims.rs, light_strength_firefly_vs_searchlight.")
    sc.description = ("Same 3 x 2.5 x 4 m room; floor (0.5, 0.45, 0.4), walls (0.7, 0.68, 0.62), ceiling 0.8. "
                      "A grey box (0.6) and a terracotta sphere (0.55, 0.3, 0.2; r 0.35). One 0.6 m x 0.6 m "
                      "ceiling luminaire facing down, not in view. firefly.gltf and searchlight.gltf are byte-for-"
                      "byte identical except the luminaire's emissiveStrength (and the titles/names).")
    return sc


def scene_heap(variant, rho):
    sc = Scene(variant, "A heap of %s (albedo %g) on ground of the same albedo" % (variant, rho))
    sc.matte(variant, (rho, rho, rho))
    g = sc.mesh("ground", variant)
    g.quad(rect_from_bounds(1, 0.0, Y, (-10, 0, -10), (10, 0, 10)), Y)
    dome, dc, dR = sc.dome("heap", variant, (0.0, 0.0, 0.0), 1.7, 0.8)
    lumps = [((-0.55, 0.62, 0.35), 0.3), ((0.6, 0.5, 0.45), 0.28), ((0.15, 0.7, -0.5), 0.3), ((-0.9, 0.25, -0.6), 0.25)]
    for i, (c, r) in enumerate(lumps):
        sc.sphere("lump%d" % i, variant, c, r, 24, 12)
    # an overcast-sky-like panel overhead: 6 m x 6 m at 4 m, facing down
    sc.area_light("overhead_panel", 1000.0, (0.0, 4.0, 0.0), NY, X, 3.0, 3.0)
    sc.on_top("heap_top", add(dc, (0.0, dR, 0.0)), note="apex of the heap")
    for i in (0, 1, 2):
        c, r = lumps[i]
        sc.on_top("lump%d_top" % i, add(c, (0.0, r, 0.0)), note="top of lump %d" % i)
    sc.on_top("ground_front", (0.3, 0.0, 2.2), note="ground in front of the heap")
    sc.look_at((0.0, 2.2, 3.4), (0.0, 0.25, 0.0), 40.0)
    sc.open_scene = True
    sc.claims = ("Survey section 2.1 / 4: mean value mapping shows coal and snow alike (mid-grey); incident "
                 "light metering keeps their albedos (0.05 vs 0.9). Measured by tests/it/survey_claims.rs, coal_and_snow.")
    sc.description = ("Ground quad 20 m x 20 m at y = 0 and a heap (a spherical cap, base radius 1.7 m, height "
                      "0.8 m, plus four part-buried spheres r 0.25-0.3 m), all of albedo %g. One 6 m x 6 m emissive "
                      "panel of 1000 cd/m2 at y = 4 m facing down (an overcast sky stand-in, not in view). No walls: "
                      "rays that leave see black. coal.gltf and snow.gltf differ only in the albedo (and names)." % rho)
    return sc


def scene_lamp():
    sc = Scene("lamp-visible", "A room with its light source in view")
    mats = room_mats(sc, GREY, WHITE, WHITE)
    sc.room(ROOM_W, ROOM_H, ROOM_D, mats)
    c, r = (0.35, 1.75, -1.0), 0.08
    sc.sphere_light("bulb", 20000.0, c, r)
    sc.watch["bulb"] = (4, 60)
    sc.matte("box", (0.6, 0.55, 0.5))
    sc.matte("sphere", (0.25, 0.4, 0.6))
    sc.box("box", "box", -0.5, -1.2, 0.6, 0.6, 0.0, 0.6, math.radians(15))
    sc.sphere("sphere", "sphere", (0.6, 0.3, -0.7), 0.3)
    sc.on_top("floor_under_bulb", (0.35, 0.0, -1.0), note="floor straight under the bulb")
    sc.on_top("floor_front", (-0.2, 0.0, 0.2), note="floor in front of the objects")
    sc.on_top("box_top", (-0.5, 0.6, -1.2), note="top face of the box")
    sc.on_top("sphere_top", (0.6, 0.6, -0.7), note="top of the sphere")
    sc.diffusor("below_bulb_air", (0.35, 1.25, -1.0), Y, note="free air 0.5 m below the bulb centre, facing up at it: E = L pi r^2 / d^2 = 20000 pi 0.08^2 / 0.5^2 = 1608 lux for a true sphere")
    std_camera(sc)
    sc.expect_emitter_visible = True
    sc.claims = ("Survey section 2 / 4: a visible light source makes linear max-to-1 (and mean value) images "
                 "too dark; 'largest non-self-emitting pixel to 1' fixes it. Measured by tests/it/survey_claims.rs, "
                 "lamp_visible_linear_max.")
    sc.description = ("Same 3 x 2.5 x 4 m room, walls and ceiling white 0.75, floor grey 0.5. The only light is a "
                      "bare bulb: an emissive UV sphere (32 x 16) of r 0.08 m at (0.35, 1.75, -1.0), 20 000 cd/m2, "
                      "in view. A box (0.6, 0.55, 0.5) and a blue sphere (0.25, 0.4, 0.6; r 0.3).")
    return sc


def all_scenes():
    out = [scene_default(), scene_backlit(), scene_red_ball(),
           scene_plate3(0.1, "dark"), scene_plate3(0.8, "bright"), scene_plate3(0.8, "bright", blackbox=True),
           scene_tr("firefly", 3.18e-4), scene_tr("searchlight", 3.18e6),
           scene_heap("coal", 0.05), scene_heap("snow", 0.9), scene_lamp()]
    return out


# --------------------------------------------------------------------------------------------
# README


def fmt_lux(x):
    if x == 0:
        return "0"
    if abs(x) >= 100:
        return "%.0f" % x
    return "%.3g" % x


README_HEAD = """# tonemeter test scenes

Commands:

    python3 scripts/make_scenes.py                # rewrite scenes/*.gltf and this README
    python3 scripts/make_scenes.py --check        # regenerate into a temp dir + validate; exit 1 on any difference
    python3 scripts/make_scenes.py --out DIR      # write somewhere else
    python3 scripts/make_scenes.py --preview DIR  # also crude 80x60 first-hit PNGs (direct light only; slow, minutes)

The validator (run on every generation) parses the written file and checks: JSON and buffer (length, base64),
bufferView ranges and alignment, accessor sizes, POSITION min/max, unit normals, indices in range, CCW winding
agreeing with `NORMAL` on every triangle, emitter winding against the intended facing (ceiling lights face
down, sphere lights out), black emitter base colour, exactly one camera, at least one emitter, 3-9 diffusors,
each exactly 1 mm off a non-emitting surface whose normal matches (or >= 1 cm from everything) and outside
every closed mesh, no emitter in view unless intended, almost no camera ray escaping, for backlit-room
that every ray through the window ends on the exterior, and the pixel coverage of the black box and the bulb.
Everything was also loaded with the `gltf` crate 1.4.1 (`gltf::import`, the project's features): all files
import, indices in range, one camera each.

Generated by `python3 scripts/make_scenes.py` (Python 3.11 standard library only). **Do not edit the
`.gltf` files or this README by hand**: change the generator and re-run it. `python3 scripts/make_scenes.py
--check` regenerates everything into a temporary directory, validates each file and fails if any committed
file differs (the project's tests call it).

Each scene is one self-contained glTF 2.0 file (JSON, one base64 data-URI buffer), deterministic (sorted
keys, floats written with 6 significant digits, vertex data rounded to micrometres then stored as float32).

## Conventions (shared by every file)

- Metres, +Y up. One perspective camera on a node (looks along its local -Z), `aspectRatio` 4:3, `yfov` in
  radians, `znear` 0.01, `zfar` 100. Mesh nodes carry no transform (vertices are in world space).
- Materials: `pbrMetallicRoughness` (`baseColorFactor` linear; matte = metallic 0, roughness 1). All
  reflecting materials are `doubleSided: true`; every surface still has a consistent front: room walls face
  into the room, boxes and spheres face out. Every primitive has flat (boxes, rooms) or smooth (spheres,
  heap) `NORMAL`s that agree with the CCW winding.
- Emitters: `baseColorFactor` black, `emissiveFactor` (max channel exactly 1) x
  `KHR_materials_emissive_strength.emissiveStrength` = luminance in **cd/m2 per linear Rec.709 channel**.
  All emitters here are white (factor [1, 1, 1]), so per channel = luminance Y. `doubleSided: false`: they
  emit from the CCW front face only (ceiling lights face -Y). `KHR_materials_emissive_strength` is in
  `extensionsUsed`, not `extensionsRequired`. No punctual lights, no sky extras (nothing needed them).
- Diffusors: bare nodes with `extras.diffusor` = `{"name", "normal"}`, and in each scene one or two with the
  plain form `"diffusor": true` (normal = the node's local +Y; the node is rotated so its +Y is the
  normal in both forms). Each sits 1 mm off the surface it meters along that surface's normal, or in free
  air. They are points: not rendered, not occluding.
- Room scenes share one room: x -1.5..1.5, y 0..2.5, z -2..2 (3 m wide, 2.5 m high, 4 m deep), closed,
  camera at (0, 1.3, 1.9) looking at (0, 0.3, -2) (backlit-room: at (0, 0.75, -2), to frame the window),
  yfov 46 degrees. From there the ceiling is out of view, so ceiling lights are not seen by the camera.

## How the illuminance numbers are computed

"Direct" = illuminance from the emitters alone (no interreflection), computed by the generator exactly for
the emitter polygons (Lambert's contour integral over each polygon clipped to the diffusor's hemisphere,
E = L/2 sum theta_i (n . gamma_i)), checked against the textbook point-under-a-corner formula for a
parallel rectangle, E = L * [x/sqrt(1+x^2) atan(y/sqrt(1+x^2)) + y/sqrt(1+y^2) atan(x/sqrt(1+y^2))] / 2
per corner rectangle (x = a/h, y = b/h). For a rough mental check: a small source of area A and luminance L
at distance d straight above gives E ~ L A / d^2. Shadowing was checked with shadow rays to 36 sub-patches
of each light (to every triangle of a sphere light); "visible" is the unshadowed part. A renderer's diffusor
reading must be at least the visible direct value (plus indirect light); the room estimate of indirect is
the integrating-sphere formula E_ind ~ rho Phi / (A (1 - rho)) (rho: area-weighted luminance albedo of all
surfaces, A their area, Phi = pi L A_light the flux of a one-sided Lambertian emitter), good to a factor of
about 2 — a sanity range, not a test value.

Emitter pixels were counted on a 40 x 30 grid of camera rays (the validator fails if a light is in view
where it should not be).
"""


def readme_section(sc, fname, data, doc, meshes, report, stats):
    lines = ["", "## `%s`" % fname, "", "*%s*" % sc.title, ""]
    lines.append("- **Survey claim:** " + sc.claims)
    lines.append("- **Geometry:** " + sc.description)
    mats = []
    for m in doc["materials"]:
        pb = m["pbrMetallicRoughness"]
        if "emissiveFactor" in m:
            L = m["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"]
            mats.append("`%s` emitter %s cd/m2 (factor %s)" % (m["name"], ("%g" % L), m["emissiveFactor"]))
        else:
            bc = pb["baseColorFactor"][:3]
            extra = "" if (pb["metallicFactor"] == 0 and pb["roughnessFactor"] == 1) else \
                ", metallic %g, roughness %g" % (pb["metallicFactor"], pb["roughnessFactor"])
            mats.append("`%s` (%g, %g, %g)%s" % (m["name"], bc[0], bc[1], bc[2], extra))
    lines.append("- **Materials (linear base colour):** " + "; ".join(mats) + ".")
    for s in sc.sources:
        lines.append("- **Light:** %s: luminance %g cd/m2, area %.4g m2, flux pi L A = %.4g lm." %
                     (s["name"], s["L"], s["area"], math.pi * s["L"] * s["area"]))
    if hasattr(sc, "exterior"):
        lines.append("- The exterior box itself (all faces %g cd/m2) is the emitter in the file; the arithmetic "
                     "treats the 1.8 m x 1.2 m window opening as the source, which is exact because every ray "
                     "from the room through the window ends on the exterior box." % sc.exterior)
    cam = sc.camera
    lines.append("- **Camera:** at (%g, %g, %g) looking at (%g, %g, %g), yfov %.4f rad (%.1f deg), aspect %.4g. "
                 "Emitter pixels %.1f %% of the image (40 x 30 ray grid)." %
                 (cam["eye"] + cam["target"] + (cam["yfov"], math.degrees(cam["yfov"]), cam["aspect"],
                                                100 * stats["emitter_frac"])))
    for wname, npx in stats["cover"].items():
        lines.append("- `%s` covers %d pixels of a 160 x 120 image (%.2f %%), one ray per pixel centre." %
                     (wname, npx, 100.0 * npx / 19200))
    lines.append("- **Triangles:** %d; file size %d bytes." % (stats["triangles"], len(data)))
    if not sc.open_scene:
        ei, rho, phi, A = indirect_estimate(sc, meshes)
        lines.append("- **Indirect (rough):** rho = %.3f, A = %.1f m2, Phi = %.4g lm -> E_ind ~ %s lux on every "
                     "surface." % (rho, A, phi, fmt_lux(ei)))
    else:
        lines.append("- **Indirect:** open scene (no room), so no integrating-sphere estimate; light reflected "
                     "from the ground and heap adds to the direct values, in proportion to the albedo.")
    lines.append("")
    lines.append("| diffusor | position (m) | normal | where | direct lux (unshadowed) | direct lux visible |")
    lines.append("| --- | --- | --- | --- | --- | --- |")
    notes = {d["name"]: d for d in sc.diffusors}
    for dname, p, n, where in report:
        res = direct_lux(sc, meshes, p, n)
        tot = sum(r[1] for r in res)
        vis = sum(r[2] for r in res)
        parts = " + ".join("%s %s" % (r[0], fmt_lux(r[1])) for r in res if r[1] > 0) if len(res) > 1 else ""
        nd = notes[dname]
        form = " (`diffusor: true`)" if nd["plain"] else ""
        lines.append("| `%s`%s | (%g, %g, %g) | (%g, %g, %g) | %s; %s | %s%s | %s |" % (
            dname, form, p[0], p[1], p[2], f6(n[0]), f6(n[1]), f6(n[2]), nd["note"], where, fmt_lux(tot),
            (" (" + parts + ")") if parts else "", fmt_lux(vis)))
    extra = getattr(sc, "extra_readme", "")
    if extra:
        lines += ["", extra]
    return "\n".join(lines) + "\n"


def build(outdir, preview=None):
    self_test()
    scenes = all_scenes()
    readme = [README_HEAD]
    summary = ["", "## Summary", "", "| file | lights (cd/m2) | direct lux at the diffusors (min..max) | triangles |",
               "| --- | --- | --- | --- |"]
    written = []
    for sc in scenes:
        fname = sc.name + ".gltf"
        data = to_gltf(sc)
        doc, meshes, report, stats = validate(fname, data, sc)
        if sc.name in ("firefly", "searchlight"):
            sc.extra_readme = tr_note(sc, meshes)
        readme.append(readme_section(sc, fname, data, doc, meshes, report, stats))
        vals = [sum(r[1] for r in direct_lux(sc, meshes, p, n)) for _, p, n, _ in report]
        summary.append("| `%s` | %s | %s..%s | %d |" % (
            fname, ", ".join("%g" % s["L"] for s in sc.sources), fmt_lux(min(vals)), fmt_lux(max(vals)),
            stats["triangles"]))
        with open(os.path.join(outdir, fname), "wb") as f:
            f.write(data)
        written.append(fname)
        if preview:
            write_preview(os.path.join(preview, sc.name + ".png"), sc, doc, meshes)
    text = readme[0] + "\n".join(summary) + "\n" + "".join(readme[1:])
    with open(os.path.join(outdir, "README.md"), "wb") as f:
        f.write(text.encode())
    written.append("README.md")
    return written


def tr_note(sc, meshes):
    L = sc.sources[0]["L"]
    p = (0.0, 0.001, -0.4)
    e = sum(r[1] for r in direct_lux(sc, meshes, p, Y))
    Lf = 0.5 * e / math.pi
    return ("Note: the room's surfaces are far dimmer than the luminaire. The floor next to the light gets "
            "about %.3g lux direct, so its luminance is about rho E / pi = %.3g cd/m2 (floor luminance albedo "
            "~0.46; with interreflection maybe twice that): about %.0fx below the luminaire's %g cd/m2. The "
            "firefly room's surfaces are near 1e-6 cd/m2 (deep scotopic), the searchlight room's near 1e4 cd/m2 "
            "(the luminance of sunlit snow)." % (e, Lf, L / Lf, L))


# --------------------------------------------------------------------------------------------
# crude preview: first hit, direct light (shadowed, Lambert) + emission, log-ish scale


def write_preview(path, sc, doc, meshes, W=80, H=60):
    import zlib
    cam = camera_of(doc)
    vals = []
    for j in range(H):
        row = []
        for i in range(W):
            d = camera_ray(cam, (i + 0.5) / W, (j + 0.5) / H)
            t, m, ti = intersect(meshes, cam["eye"], d)
            if m is None:
                row.append((0.0, 0.0, 0.0))
                continue
            if m["emissive"]:
                row.append(tuple(m["emission"]))
                continue
            g = m["tp"][ti][3]
            if dot(g, d) > 0:
                g = mul(g, -1.0)
            p = add(add(cam["eye"], mul(d, t)), mul(g, 1e-4))
            e = sum(r[2] for r in direct_lux(sc, meshes, p, g)) + 0.05 * sum(s["L"] for s in sc.sources) * 0.01
            bc = m["mat"]["pbrMetallicRoughness"]["baseColorFactor"]
            row.append(tuple(bc[k] * e / math.pi for k in range(3)))
        vals.append(row)
    ys = sorted(lum(v) for r in vals for v in r if lum(v) > 0)
    ref = ys[len(ys) // 2] if ys else 1.0
    raw = bytearray()
    for r in vals:
        raw.append(0)
        for v in r:
            for k in range(3):
                x = v[k] / (ref * 2.5)
                x = x / (1 + x) * 1.6
                raw.append(max(0, min(255, int(255 * min(1.0, x) ** (1 / 2.2)))))
    def chunk(t, b):
        c = struct.pack(">I", len(b)) + t + b
        return c + struct.pack(">I", zlib.crc32(t + b) & 0xffffffff)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", W, H, 8, 2, 0, 0, 0)) + \
        chunk(b"IDAT", zlib.compress(bytes(raw), 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def main(argv):
    args = argv[1:]
    preview = None
    if "--preview" in args:
        preview = args[args.index("--preview") + 1]
        os.makedirs(preview, exist_ok=True)
    try:
        if "--check" in args:
            with tempfile.TemporaryDirectory() as tmp:
                names = build(tmp, preview)
                bad = []
                for n in names:
                    committed = os.path.join(SCENES_DIR, n)
                    with open(os.path.join(tmp, n), "rb") as f:
                        new = f.read()
                    if not os.path.exists(committed):
                        bad.append(n + " (missing)")
                        continue
                    with open(committed, "rb") as f:
                        if f.read() != new:
                            bad.append(n)
                if bad:
                    print("make_scenes --check: differs from the generator: " + ", ".join(bad), file=sys.stderr)
                    return 1
                print("make_scenes --check: %d files valid and up to date" % len(names))
                return 0
        out = SCENES_DIR
        if "--out" in args:
            out = args[args.index("--out") + 1]
        os.makedirs(out, exist_ok=True)
        names = build(out, preview)
        print("wrote %d files to %s" % (len(names), out))
        return 0
    except Fail as e:
        print("make_scenes: validation failed: %s" % e, file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
