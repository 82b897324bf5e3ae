#!/usr/bin/env python3
"""Time to error: tonemeter against Mitsuba 3 and Blender's Cycles on the same frame.

Usage (outside CI: it installs packages and keeps both cores busy for minutes):

    cargo bench --bench time_to_error            # builds tonemeter, then runs this script
    python3 scripts/time_to_error.py --tonemeter target/release/tonemeter --work target/time-to-error

What it installs, and when it skips:
- `numpy` and `mitsuba` with pip if they are missing (mitsuba also reads the EXR files).
  Mitsuba's `llvm_ad_rgb` variant needs Debian's `libllvm19` (`apt-get install -y libllvm19`,
  run only when this script is root and the library is missing). Without it Mitsuba is
  skipped with the reason (its `scalar_rgb` variant is not what the comparison is about).
- Cycles: a Python that imports `bpy` — `$BPY_PYTHON` if set, else `python3` if it has bpy,
  else a venv `WORK/bpyenv` with `pip install bpy` (the wheel needs Python 3.11). If none
  works, Cycles is skipped with the reason.

The frame: each scene's glTF made Lambertian by the rules of `crosscheck_mitsuba.py`
(texture averages, no metals, no specular lobe), with the transmissive meshes (glass)
removed and alpha masks dropped, so that the three renderers see the same geometry,
reflectances, emitters and camera: tonemeter renders that glTF, Mitsuba the same triangles
as PLY with `twosided(diffuse)`, Cycles the glTF through Blender's importer with every
material replaced by a Diffuse BSDF (and Emission) of the same colours. The living room
has no light of its own: it gets a uniform sky of 1000 cd/m² (a sidecar for tonemeter, a
`constant` emitter for Mitsuba, the world colour for Cycles) through its open windows.

The measurement: path length DEPTH segments for all (tonemeter `--max-depth DEPTH`,
Mitsuba `path` `max_depth DEPTH`, Cycles `max_bounces DEPTH − 2`: Cycles counts bounces
after the first hit, with its light sample on top), box pixel filters, no clamping, no
adaptive sampling, no denoising. Each renderer (and each of its variants: Cycles with and
without path guiding; tonemeter with and without guiding when `tonemeter render --help`
offers `--guiding`) renders its own reference at REF_SPP (cached in WORK keyed by scene,
settings and renderer version), then a ladder of spp, each over SEEDS seeds. The error of
a render is the relative MSE of luminance per pixel, mean_p (Y_p − R_p)² / (R_p² + ε²),
ε = 1 % of the reference's mean luminance (dark pixels would otherwise dominate), averaged
over the seeds, with the reference's own share removed (the reference is an independent
estimate with spp/REF_SPP of the rung's variance: measured / (1 + spp/REF_SPP)). The time of
a rung is the render only (mean over the seeds): tonemeter's report `timing_s.render`
(without scene load and BVH build), Mitsuba's `mi.render` after a warm-up render at the
same spp (without the kernel compile), Cycles' `bpy.ops.render.render` with persistent
data after a warm-up (without the BVH build). The time to the common error target (the
largest of the renderers' errors at their top rung) is interpolated log–log between the
rungs that bracket it. The table and the ratios come last.
"""

import argparse
import hashlib
import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

LUMA = (0.212639, 0.71516868, 0.07219232)
SKY_CD_M2 = 1000.0
CONVERSION_VERSION = "tte-v1"

SCENES = {
    # name: (glb relative to the scenes folder, resolution WxH, sky luminance or None)
    "staircase": ("staircase/staircase.glb", (90, 160), None),
    "living-room": ("living-room/living-room.glb", (160, 90), SKY_CD_M2),
}


def log(msg):
    print(msg, flush=True)


# ---------------------------------------------------------------------------------------
# Packages


def ensure_numpy_mitsuba():
    missing = [m for m in ("numpy", "mitsuba") if importlib.util.find_spec(m) is None]
    if missing:
        log(f"installing with pip: {' '.join(missing)}")
        try:
            subprocess.check_call([sys.executable, "-m", "pip", "install", "--quiet", *missing])
        except subprocess.CalledProcessError as e:
            return f"pip install {' '.join(missing)} failed ({e})"
        importlib.invalidate_caches()
    return None


def mitsuba_llvm(mi):
    """Set llvm_ad_rgb; install libllvm19 with apt if missing and root. None or a reason."""

    def try_set():
        try:
            mi.set_variant("llvm_ad_rgb")
            mi.load_dict({"type": "scene"})  # the JIT loads libLLVM here
            return None
        except Exception as e:  # noqa: BLE001 - report the reason
            return str(e).splitlines()[0]

    why = try_set()
    if why is None:
        return None
    if os.geteuid() == 0 and shutil.which("apt-get"):
        log(f"mitsuba llvm_ad_rgb unavailable ({why}); installing libllvm19 with apt-get")
        r = subprocess.run(["apt-get", "install", "-y", "libllvm19"], capture_output=True)
        if r.returncode == 0:
            why = try_set()
            if why is None:
                return None
    return f"Mitsuba variant llvm_ad_rgb unavailable: {why} (needs libllvm19)"


def find_bpy_python(work):
    """A Python that imports bpy, installing it into a venv if needed; (path, None) or
    (None, reason)."""
    cands = [os.environ["BPY_PYTHON"]] if os.environ.get("BPY_PYTHON") else []
    cands += [sys.executable, str(work / "bpyenv/bin/python")]
    for p in cands:
        if Path(p).exists() and subprocess.run(
            [p, "-c", "import bpy, numpy"], capture_output=True
        ).returncode == 0:
            return p, None
    venv = work / "bpyenv"
    log(f"installing bpy with pip into {venv} (a few hundred MB)")
    try:
        subprocess.check_call([sys.executable, "-m", "venv", str(venv)])
        subprocess.check_call([str(venv / "bin/python"), "-m", "pip", "install", "--quiet",
                               "bpy", "numpy"])
        return str(venv / "bin/python"), None
    except (subprocess.CalledProcessError, OSError) as e:
        return None, f"cannot install bpy ({e}; the bpy wheel needs Python 3.11)"


# ---------------------------------------------------------------------------------------
# The frame


def file_hash(path, extra=""):
    h = hashlib.sha256(extra.encode())
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:16]


def prepare_scene(np, mi, name, src, sky, work):
    """WORK/NAME-HASH/ with lambert.glb (+ lambert.toml with the sky) and ply/; cached."""
    import crosscheck_mitsuba as xc

    key = file_hash(src, CONVERSION_VERSION + str(sky))
    d = work / f"{name}-{key}"
    meta_path = d / "frame.json"
    if meta_path.is_file():
        return d, json.loads(meta_path.read_text())
    shutil.rmtree(d, ignore_errors=True)
    (d / "ply").mkdir(parents=True)
    doc0, binc = xc.read_glb(src)
    with tempfile.TemporaryDirectory() as tmp:
        doc, albedo, _notes = xc.lambertize(np, mi, doc0, binc, tmp)
    glass = {i for i, m in enumerate(doc0["materials"])
             if "KHR_materials_transmission" in m.get("extensions", {})}
    removed = 0
    for mesh in doc["meshes"]:
        keep = [p for p in mesh["primitives"] if p.get("material", -1) not in glass]
        removed += len(mesh["primitives"]) - len(keep)
        mesh["primitives"] = keep
    dead = {i for i, m in enumerate(doc["meshes"]) if not m["primitives"]}
    for n in doc["nodes"]:
        if n.get("mesh") in dead:
            del n["mesh"]
    for m in doc["materials"]:
        m.pop("alphaMode", None)
        m.pop("alphaCutoff", None)
    # A mesh without primitives is not valid glTF: drop the emptied meshes, renumber.
    order = [i for i in range(len(doc["meshes"])) if i not in dead]
    renum = {old: new for new, old in enumerate(order)}
    doc["meshes"] = [doc["meshes"][i] for i in order]
    for n in doc["nodes"]:
        if "mesh" in n:
            n["mesh"] = renum[n["mesh"]]
    xc.write_glb(d / "lambert.glb", doc, binc)
    if sky is not None:
        (d / "lambert.toml").write_text(
            f'geometry = "lambert.glb"\n\n[sky]\nmodel = "uniform"\nluminance_cd_m2 = {sky}\n')
    meshes, ntri = xc.export_meshes(np, doc, binc, d / "ply")
    cam, _ = xc.camera_and_diffusors(np, doc)
    meta = {
        "triangles": ntri,
        "glass_primitives_removed": removed,
        "meshes": [[str(p), mat, has_n, n] for p, mat, has_n, n in meshes],
        "albedo": albedo,
        "camera": {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in cam.items()},
        "sky_cd_m2": sky,
    }
    meta_path.write_text(json.dumps(meta))
    return d, meta


def luminance(rgb):
    return LUMA[0] * rgb[..., 0] + LUMA[1] * rgb[..., 1] + LUMA[2] * rgb[..., 2]


# ---------------------------------------------------------------------------------------
# Renderers. Each is an object with .name, .version, .render(spp, seed) -> (Y, seconds),
# and .close().


class Tonemeter:
    def __init__(self, exe, frame_dir, meta, res, depth, variant, np, mi):
        self.exe, self.np, self.mi = exe, np, mi
        self.scene = frame_dir / ("lambert.toml" if meta["sky_cd_m2"] else "lambert.glb")
        self.res, self.depth, self.variant = res, depth, variant
        self.name = "tonemeter" + (f" guiding {variant}" if variant else "")
        ver = subprocess.run([exe, "--version"], capture_output=True, text=True).stdout.strip()
        self.version = f"{ver} {file_hash(exe)}"
        self.tmp = Path(tempfile.mkdtemp(prefix="tte-tm-"))

    def render(self, spp, seed):
        cmd = [str(self.exe), "render", str(self.scene), "--spp", str(spp), "--seed",
               str(seed), "--resolution", f"{self.res[0]}x{self.res[1]}", "--max-depth",
               str(self.depth), "--diffusor-spp", "1", "--out", str(self.tmp)]
        if self.variant:
            cmd += ["--guiding", self.variant]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)}: {r.stderr.strip()}")
        rep = json.loads((self.tmp / "lambert.json").read_text())
        bm = self.mi.Bitmap(str(self.tmp / "lambert.exr"))
        a = self.np.array(bm, dtype=self.np.float64)
        names = [f.name for f in bm.struct_()]
        rgb = self.np.stack([a[:, :, names.index(c)] for c in "RGB"], axis=-1)
        return luminance(rgb), float(rep["timing_s"]["render"])

    def close(self):
        shutil.rmtree(self.tmp, ignore_errors=True)


class Mitsuba:
    def __init__(self, frame_dir, meta, res, depth, np, mi):
        import crosscheck_mitsuba as xc

        self.np, self.mi = np, mi
        self.name = "Mitsuba llvm_ad_rgb"
        self.version = f"mitsuba {mi.__version__} llvm_ad_rgb"
        # Emitters: the glTF materials' luminance, read back from the lambert glb.
        doc, _ = xc.read_glb(frame_dir / "lambert.glb")
        meshes = [(Path(p), mat, has_n, n) for p, mat, has_n, n in meta["meshes"]]
        cam = {k: (np.array(v) if isinstance(v, list) else v) for k, v in meta["camera"].items()}
        d = self._scene_dict(xc, meshes, doc, meta, cam, res, depth)
        t0 = time.time()
        self.scene = mi.load_dict(d)
        self.load_s = time.time() - t0
        self.warm = set()

    def _scene_dict(self, xc, meshes, doc, meta, cam, res, depth):
        if meta["sky_cd_m2"] is None:
            return xc.mitsuba_scene(self.mi, self.np, meshes, doc, meta["albedo"], cam, res,
                                    depth, 1)
        # xc.mitsuba_scene insists on an emissive material; the living room has only sky.
        shapes = {}
        for path, mat, has_n, _ in meshes:
            rgb = meta["albedo"][mat] if mat >= 0 else [1.0, 1.0, 1.0]
            shapes[path.stem] = {
                "type": "ply", "filename": str(path), "face_normals": not has_n,
                "bsdf": {"type": "twosided", "bsdf": {
                    "type": "diffuse", "reflectance": {"type": "rgb", "value": rgb}}},
            }
        eye = cam["eye"]
        return {
            "type": "scene",
            "integrator": {"type": "path", "max_depth": depth, "hide_emitters": False},
            "sensor": {
                "type": "perspective", "fov": math.degrees(cam["yfov"]), "fov_axis": "y",
                "near_clip": 1e-4, "far_clip": 1e5,
                "to_world": self.mi.ScalarTransform4f().look_at(
                    origin=eye.tolist(), target=(eye + cam["forward"]).tolist(),
                    up=cam["up"].tolist()),
                "film": {"type": "hdrfilm", "width": res[0], "height": res[1],
                         "rfilter": {"type": "box"}, "pixel_format": "rgb",
                         "component_format": "float32"},
                "sampler": {"type": "independent", "sample_count": 1},
            },
            "sky": {"type": "constant",
                    "radiance": {"type": "rgb", "value": [meta["sky_cd_m2"]] * 3}},
            **shapes,
        }

    def render(self, spp, seed):
        mi, np = self.mi, self.np
        if spp not in self.warm:  # the first render at an spp compiles its kernel
            mi.render(self.scene, seed=10_000_000 + spp, spp=spp)
            self.warm.add(spp)
        t0 = time.time()
        img = mi.render(self.scene, seed=seed, spp=spp)
        img = np.array(img, dtype=np.float64)  # forces evaluation
        return luminance(img), time.time() - t0

    def close(self):
        pass


class Cycles:
    """A bpy worker process, driven over stdin/stdout with one JSON line per request."""

    def __init__(self, py, frame_dir, meta, res, depth, guiding, np):
        self.np = np
        self.name = "Cycles guiding " + ("on" if guiding else "off")
        spec = {"glb": str(frame_dir / "lambert.glb"), "res": res, "depth": depth,
                "guiding": guiding, "sky": meta["sky_cd_m2"]}
        self.tmp = Path(tempfile.mkdtemp(prefix="tte-cy-"))
        self.proc = subprocess.Popen(
            [py, str(HERE / "blender/time_to_error_cycles.py"), json.dumps(spec)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        hello = self._read()
        self.version = f"Cycles (bpy {hello['version']})"

    def _read(self):
        while True:
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError("the bpy worker ended")
            if line.startswith("@@"):
                return json.loads(line[2:])

    def render(self, spp, seed):
        out = self.tmp / "y.npy"
        self.proc.stdin.write(json.dumps({"spp": spp, "seed": seed, "out": str(out)}) + "\n")
        self.proc.stdin.flush()
        r = self._read()
        return self.np.load(out), r["seconds"]

    def close(self):
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=60)
        finally:
            shutil.rmtree(self.tmp, ignore_errors=True)


# ---------------------------------------------------------------------------------------
# Measurement


def reference(np, r, work, scene_key, ref_spp, chunk):
    """The renderer's own converged reference: ref_spp as chunks of `chunk` spp averaged
    over distinct seeds (bounded memory for Mitsuba's wavefronts); cached."""
    key = hashlib.sha256(f"{scene_key} {r.name} {r.version} {ref_spp} {chunk}".encode())
    path = work / f"reference-{key.hexdigest()[:16]}.npy"
    if path.is_file():
        return np.load(path), 0.0
    n = max(1, ref_spp // chunk)
    acc, secs = 0.0, 0.0
    for k in range(n):
        y, s = r.render(min(chunk, ref_spp), 900_000 + k)
        acc, secs = acc + y, secs + s
    ref = acc / n
    np.save(path, ref)
    return ref, secs


def rel_mse(np, y, ref):
    eps = 0.01 * float(ref.mean())
    return float(np.mean((y - ref) ** 2 / (ref**2 + eps**2)))


def time_to_reach(points, target):
    """First time a (time, error) curve reaches target, log-log interpolation."""
    if not points:
        return None
    if points[0][1] <= target:
        return points[0][0]
    for (t0, e0), (t1, e1) in zip(points, points[1:]):
        if e0 > target >= e1 and min(t0, t1, e1) > 0:
            f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
    return None


def overhead(rows):
    """Fixed cost per render (s): the intercept of a least-squares line time = a + b·spp
    over the rungs, at least 0."""
    xs = [r["spp"] for r in rows]
    ys = [r["seconds"] for r in rows]
    n = len(xs)
    if n < 2:
        return 0.0
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx else 0.0
    return max(0.0, min(my - b * mx, min(ys) * 0.999))


def ladder(np, r, ref, ladder_spp, seeds, ref_spp):
    rows = []
    for spp in ladder_spp:
        errs, secs = [], []
        for s in range(seeds):
            y, t = r.render(spp, 1 + s)
            errs.append(rel_mse(np, y, ref) / (1.0 + spp / ref_spp))
            secs.append(t)
        m = float(np.mean(errs))
        se = float(np.std(errs, ddof=1) / math.sqrt(len(errs))) if len(errs) > 1 else 0.0
        rows.append({"spp": spp, "seconds": float(np.mean(secs)), "rel_mse": m,
                     "rel_mse_se": se})
        log(f"    {r.name:24} {spp:5} spp  {np.mean(secs):8.3f} s  rel. MSE {m:.4e} ± {se:.1e}")
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tonemeter", type=Path, default=REPO / "target/release/tonemeter")
    ap.add_argument("--work", type=Path, default=REPO / "target/time-to-error")
    ap.add_argument("--scenes-dir", type=Path, default=REPO.parent / "shared/scenes",
                    help="folder holding staircase/ and living-room/")
    ap.add_argument("--scenes", default="staircase,living-room")
    ap.add_argument("--renderers", default="tonemeter,mitsuba,cycles")
    ap.add_argument("--depth", type=int, default=6)
    ap.add_argument("--spp", default="1,2,4,8,16", help="the ladder")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--ref-spp", type=int, default=256)
    ap.add_argument("--json", type=Path, help="also write the results here")
    args = ap.parse_args()
    if args.seeds < 4:
        sys.exit("--seeds must be at least 4")
    ladder_spp = sorted({int(x) for x in args.spp.split(",")})
    if args.ref_spp < 8 * ladder_spp[-1]:
        sys.exit("--ref-spp must be at least 8 x the largest rung")
    work = args.work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    wanted = set(args.renderers.split(","))

    why = ensure_numpy_mitsuba()
    if why:
        sys.exit(f"cannot run: {why} (numpy and mitsuba read and convert the scenes)")
    import numpy as np
    import mitsuba as mi

    skip = {}
    mi_why = mitsuba_llvm(mi) if "mitsuba" in wanted else "not asked for"
    if mi_why:
        skip["Mitsuba"] = mi_why
        mi.set_variant("scalar_rgb")  # still reads EXR files
    bpy_py, cy_why = find_bpy_python(work) if "cycles" in wanted else (None, "not asked for")
    if cy_why:
        skip["Cycles"] = cy_why
    helptext = subprocess.run([str(args.tonemeter), "render", "--help"], capture_output=True,
                              text=True).stdout
    tm_variants = ["off", "on"] if "--guiding" in helptext else [None]
    if tm_variants == [None]:
        log("tonemeter render has no --guiding: tonemeter renders without guiding only")
    for k, v in skip.items():
        log(f"skipping {k}: {v}")

    results = {}
    for sname in args.scenes.split(","):
        rel, res, sky = SCENES[sname]
        src = args.scenes_dir / rel
        if not src.is_file():
            log(f"skipping scene {sname}: {src} not found")
            continue
        frame_dir, meta = prepare_scene(np, mi, sname, src, sky, work)
        log(f"\n{sname}: {meta['triangles']} triangles ({meta['glass_primitives_removed']} glass "
            f"primitives removed), {res[0]}x{res[1]} px, depth {args.depth}, reference "
            f"{args.ref_spp} spp, ladder {ladder_spp} x {args.seeds} seeds")
        makers = []
        if "tonemeter" in wanted:
            for v in tm_variants:
                makers.append(lambda v=v: Tonemeter(args.tonemeter, frame_dir, meta, res,
                                                    args.depth, v, np, mi))
        if "Mitsuba" not in skip:
            makers.append(lambda: Mitsuba(frame_dir, meta, res, args.depth, np, mi))
        if "Cycles" not in skip:
            for g in (False, True):
                makers.append(lambda g=g: Cycles(bpy_py, frame_dir, meta, res, args.depth, g,
                                                 np))
        scene_res = {}
        for make in makers:
            r = make()
            try:
                ref, ref_s = reference(np, r, work, f"{frame_dir.name} {res} {args.depth}",
                                       args.ref_spp, 64)
                log(f"  {r.name} ({r.version}): reference "
                    + (f"rendered in {ref_s:.1f} s" if ref_s else "cached"))
                scene_res[r.name] = ladder(np, r, ref, ladder_spp, args.seeds, args.ref_spp)
            except Exception as e:  # noqa: BLE001 - one renderer's failure is reported
                log(f"  {r.name}: failed ({e}); left out")
            finally:
                r.close()
        results[sname] = scene_res

    # The table, then the ratios, last.
    print("\n" + "=" * 78)
    print(f"time to a common error (relative MSE of luminance per pixel, {args.seeds} seeds, "
          f"depth {args.depth}, render time only)")
    ratios = []
    for sname, rs in results.items():
        if not rs:
            continue
        target = max(rows[-1]["rel_mse"] for rows in rs.values())
        print(f"\n{sname}: target relative MSE {target:.4e} (the largest top-rung error)")
        print(f"  {'renderer':24} {'samples/s (top rung)':>20} {'overhead (s)':>13} "
              f"{'time to target (s)':>19} {'sampling only (s)':>18}")
        tt, tt0 = {}, {}
        for name, rows in rs.items():
            pts = [(r["seconds"], r["rel_mse"]) for r in rows]
            over = overhead(rows)
            tt[name] = time_to_reach(pts, target)
            tt0[name] = time_to_reach([(t - over, e) for t, e in pts], target)
            top = rows[-1]
            w, h = SCENES[sname][1]
            rate = top["spp"] * w * h / top["seconds"]
            nan = float("nan")
            print(f"  {name:24} {rate / 1e6:>16.3f} M/s {over:>13.3f} "
                  f"{tt[name] or nan:>19.3f} {tt0[name] or nan:>18.3f}")

        def ratio(a, b, label):
            ta, tb = tt.get(a), tt.get(b)
            sa, sb = tt0.get(a), tt0.get(b)
            if ta and tb:
                only = f"{sa / sb:6.3f}" if sa and sb else "   n/a"
                ratios.append(f"  {sname:12} {label:40} {ta / tb:6.3f}   {only}")

        tm = "tonemeter guiding on" if "tonemeter guiding on" in tt else "tonemeter"
        ratio(tm, "Mitsuba llvm_ad_rgb", f"{tm} / Mitsuba")
        ratio(tm, "Cycles guiding on", f"{tm} / Cycles guided")
        ratio(tm, "Cycles guiding off", f"{tm} / Cycles unguided")
        ratio("Cycles guiding on", "Cycles guiding off", "Cycles guided / unguided")
        ratio("tonemeter guiding on", "tonemeter guiding off", "tonemeter guided / unguided")
    for k, v in skip.items():
        print(f"skipped {k}: {v}")
    print("\nratios of the time to the common error (< 1: the first is faster); "
          "render time, then sampling only")
    for line in ratios:
        print(line)
    if args.json:
        args.json.write_text(json.dumps({"results": results, "skipped": skip}, indent=1))
    return 0


if __name__ == "__main__":
    os.nice(5)
    sys.exit(main())
