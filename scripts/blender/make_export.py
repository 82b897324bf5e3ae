#!/usr/bin/env python3
"""Build a small scene in Blender (the `bpy` module from PyPI), render it with Cycles and export
it to glTF as a user would; then render the export with tonemeter and compare the two.

This regenerates `scenes/blender-export.gltf` (+ `.bin`) and measures the factor between
Blender's emission strength and tonemeter's emission unit (README "From Blender"). The project's
tests do not need it (they render the committed export).

Usage (Python 3.11 with `pip install bpy==5.0.1`):

    python scripts/blender/make_export.py --out DIR                      # export + Cycles renders
    python scripts/blender/make_export.py --out DIR --tonemeter BIN      # ... and the comparison
    python scripts/blender/make_export.py --out DIR --install            # ... and copy to scenes/

The scene, in Blender's Z-up metres: a 4 m x 4 m floor at z = 0 (Principled BSDF, base colour
0.8, Metallic 0, Specular IOR Level 0: Lambertian), a point light of POWER_W watts at
(-1, 0, 1) with radius 0, a 0.6 m x 0.6 m quad at (1, 0, 0.5) facing down with an Emission
Strength of STRENGTH (base colour black), a camera, and two Empties with the custom property
`diffusor = 1.0` 1 mm above the floor under the light and under the quad. The world is black,
so the floor sees only the light and the quad (the quad is black: nothing is reflected twice).

The comparison renders, at 64x48 px, with Cycles (CPU, no denoising, no clamping, no light
threshold, view transform Standard, exposure 0, 1-px box filter, float EXR): the full scene, the
point light alone (quad strength 0) and the quad alone (light hidden); and with tonemeter the
exported file, the same file without its light, and with `--emission-scale 0` (the light
alone). It prints region means with standard errors (from the pixel scatter) and the ratios.
"""
import argparse
import json
import math
import os
import shutil
import subprocess
import sys

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

POWER_W = 100.0  # point light power (Blender Watts)
STRENGTH = 10.0  # Emission Strength of the quad
EMITTER_SIZE = 0.6  # m, side of the square quad
ALBEDO = 0.8
WIDTH, HEIGHT = 64, 48
SAMPLES = 2048


def clear():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def principled(name, base, strength=0.0):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    p.inputs["Base Color"].default_value = (*base, 1.0)
    p.inputs["Metallic"].default_value = 0.0
    p.inputs["Roughness"].default_value = 1.0
    p.inputs["Specular IOR Level"].default_value = 0.0
    p.inputs["Emission Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    p.inputs["Emission Strength"].default_value = strength
    return m


def quad(name, size, location, rotation, material):
    bpy.ops.mesh.primitive_plane_add(size=size, location=location, rotation=rotation)
    o = bpy.context.active_object
    o.name = name
    o.data.name = name
    o.data.materials.append(material)
    return o


def build():
    clear()
    scene = bpy.context.scene
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world

    quad("floor", 4.0, (0, 0, 0), (0, 0, 0), principled("floor", (ALBEDO,) * 3))
    # Rotated 180° about X: the plane's normal points down, at the floor.
    quad("emitter", EMITTER_SIZE, (1, 0, 0.5), (math.pi, 0, 0), principled("emitter", (0, 0, 0), STRENGTH))

    light = bpy.data.lights.new("bulb", type="POINT")
    light.energy = POWER_W
    light.shadow_soft_size = 0.0  # a true point: intensity P/4π in every direction
    lo = bpy.data.objects.new("bulb", light)
    lo.location = (-1, 0, 1)
    scene.collection.objects.link(lo)

    cam = bpy.data.cameras.new("camera")
    cam.lens = 35.0
    co = bpy.data.objects.new("camera", cam)
    co.location = (0, -2.4, 4.2)
    scene.collection.objects.link(co)
    target = bpy.data.objects.new("target", None)
    target.location = (0, 0, 0.1)
    scene.collection.objects.link(target)
    track = co.constraints.new("TRACK_TO")
    track.target = target
    track.track_axis = "TRACK_NEGATIVE_Z"
    track.up_axis = "UP_Y"
    bpy.context.view_layer.update()
    co.matrix_world = co.matrix_world.copy()  # bake the constraint
    co.constraints.remove(track)
    bpy.data.objects.remove(target)
    scene.camera = co

    for name, x in (("under_bulb", -1.0), ("under_emitter", 1.0)):
        e = bpy.data.objects.new(name, None)
        e.empty_display_type = "SINGLE_ARROW"
        e.location = (x, 0, 0.001)
        e["diffusor"] = 1.0  # Blender's default custom property: a float
        scene.collection.objects.link(e)

    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y, r.resolution_percentage = WIDTH, HEIGHT, 100
    r.film_transparent = False
    r.filter_size = 0.01  # near a box filter: a pixel averages its own area only
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    r.image_settings.exr_codec = "ZIP"
    c = scene.cycles
    c.device = "CPU"
    c.samples = SAMPLES
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.light_sampling_threshold = 0.0
    c.seed = 1
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    return scene


def cycles_render(scene, path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def export(path):
    bpy.ops.export_scene.gltf(
        filepath=path,
        export_format="GLTF_SEPARATE",
        export_cameras=True,  # Include > Cameras (off by default)
        export_lights=True,  # Include > Punctual Lights (off by default)
        export_extras=True,  # Include > Custom Properties (off by default)
        export_import_convert_lighting_mode="SPEC",  # Data > Lighting > Lighting Mode: Standard (default)
        export_yup=True,  # Transform > +Y Up (default)
    )


def read_exr(path):
    """Linear RGB rows (top row first) of a flat EXR, read through Blender."""
    img = bpy.data.images.load(path, check_existing=False)
    img.colorspace_settings.name = "Non-Color"  # no view transform: the stored numbers
    w, h = img.size
    px = list(img.pixels)
    ch = img.channels
    rows = []
    for y in range(h - 1, -1, -1):  # Blender's rows run bottom-up
        rows.append([px[(y * w + x) * ch:(y * w + x) * ch + 3] for x in range(w)])
    bpy.data.images.remove(img)
    return rows


def luminance(rgb):
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]


def region(rows, box):
    """Mean luminance of a box (x0, y0, x1, y1), exclusive ends, with its standard error."""
    x0, y0, x1, y1 = box
    v = [luminance(rows[y][x]) for y in range(y0, y1) for x in range(x0, x1)]
    n = len(v)
    m = sum(v) / n
    if n == 1:
        return m, float("nan")
    return m, math.sqrt(sum((a - m) ** 2 for a in v) / (n - 1) / n)


def project(scene, p):
    """Pixel (x, y from the top) of a Blender world point, through the scene camera."""
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector
    co = world_to_camera_view(scene, scene.camera, Vector(p))
    return co.x * WIDTH, (1 - co.y) * HEIGHT


def floor_point(scene, px, py):
    """Where the ray through the centre of pixel (px, py) (from the top) meets the floor z = 0."""
    cam = scene.camera
    tr, br, bl, tl = [cam.matrix_world @ v for v in cam.data.view_frame(scene=scene)]
    u, v = (px + 0.5) / WIDTH, (py + 0.5) / HEIGHT
    target = (tl * (1 - u) + tr * u) * (1 - v) + (bl * (1 - u) + br * u) * v
    o = cam.matrix_world.translation
    d = target - o
    return o - d * (o.z / d.z)


def light_closed_form(scene, box):
    """Mean over a box of the floor's radiance from the point light alone, in Cycles' units:
    ρ/π · (P/4π) · cos θ / r² at each pixel's floor point."""
    x0, y0, x1, y1 = box
    v = []
    for y in range(y0, y1):
        for x in range(x0, x1):
            p = floor_point(scene, x, y)
            d = bpy.data.objects["bulb"].location - p
            v.append(ALBEDO / math.pi * POWER_W / (4 * math.pi) * d.z / d.length ** 3)
    return sum(v) / len(v)


def pixel_ratio(num, den, box):
    """Mean over a box of the per-pixel ratio num/den, with its standard error (the ratio
    cancels the gradients within the box, so its scatter is the noise of the two renders)."""
    x0, y0, x1, y1 = box
    v = [luminance(num[y][x]) / luminance(den[y][x]) for y in range(y0, y1) for x in range(x0, x1)]
    n = len(v)
    m = sum(v) / n
    return m, math.sqrt(sum((a - m) ** 2 for a in v) / (n - 1) / n) if n > 1 else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--tonemeter")
    ap.add_argument("--install", action="store_true", help="copy the export to scenes/")
    ap.add_argument("--spp", type=int, default=4096, help="tonemeter samples per pixel")
    a = ap.parse_args()
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)

    scene = build()
    gltf = os.path.join(out, "blender-export.gltf")
    export(gltf)
    if a.install:
        for ext in ("gltf", "bin"):
            shutil.copy(os.path.join(out, "blender-export." + ext), os.path.join(ROOT, "scenes"))

    emitter = bpy.data.objects["emitter"]
    light = bpy.data.objects["bulb"]
    cycles_render(scene, os.path.join(out, "cycles-all.exr"))
    emitter.data.materials[0].node_tree.nodes["Principled BSDF"].inputs["Emission Strength"].default_value = 0.0
    cycles_render(scene, os.path.join(out, "cycles-light.exr"))
    emitter.data.materials[0].node_tree.nodes["Principled BSDF"].inputs["Emission Strength"].default_value = STRENGTH
    light.hide_render = True
    cycles_render(scene, os.path.join(out, "cycles-emitter.exr"))
    light.hide_render = False

    # Regions: the emitter seen directly (pixels wholly inside it), the floor under the light
    # (the pixel at the foot of the light, and a 5x5 box), the floor in front of the quad.
    def box_at(p, r):
        x, y = project(scene, p)
        return (int(x) - r, int(y) - r, int(x) + r + 1, int(y) + r + 1)
    boxes = {
        "emitter seen": box_at((1, 0, 0.5), 1),
        "floor at the light's foot": box_at((-1, 0, 0), 0),
        "floor around the light's foot": box_at((-1, 0, 0), 2),
        "floor in front of the quad": box_at((1, -0.5, 0), 1),
    }
    print("regions (pixel boxes x0, y0, x1, y1):", json.dumps(boxes))
    cyc = {k: read_exr(os.path.join(out, "cycles-%s.exr" % k)) for k in ("all", "light", "emitter")}
    for name, b in boxes.items():
        print("Cycles    %-30s all %.5g ± %.2g, light alone %.5g ± %.2g, quad alone %.5g ± %.2g" % (
            name, *region(cyc["all"], b), *region(cyc["light"], b), *region(cyc["emitter"], b)))
    # Cycles' own units, if a point light of power P has intensity P/4π and Emission Strength
    # is a radiance: the floor has radiance ρ/π · (P/4π) cos θ/r², the quad seen its strength.
    for name in ("floor at the light's foot", "floor around the light's foot"):
        print("closed form (Cycles units), light alone, %s: ρ/π · (P/4π) cos θ/r² = %.5g" %
              (name, light_closed_form(scene, boxes[name])))
    print("closed form (Cycles units), quad seen: Emission Strength = %.5g" % STRENGTH)

    if not a.tonemeter:
        return 0
    # tonemeter: the export as it is, the light alone (--emission-scale 0), the quad alone
    # (the same file without KHR_lights_punctual).
    with open(gltf) as f:
        doc = json.load(f)
    for n in doc["nodes"]:
        n.get("extensions", {}).pop("KHR_lights_punctual", None)
    doc.get("extensions", {}).pop("KHR_lights_punctual", None)
    doc["extensionsUsed"] = [e for e in doc.get("extensionsUsed", []) if e != "KHR_lights_punctual"]
    nolight = os.path.join(out, "blender-export-nolight.gltf")
    with open(nolight, "w") as f:
        json.dump(doc, f)
    tm = {}
    for key, scene_file, scale in (("all", gltf, "1"), ("light", gltf, "0"),
                                   ("emitter", nolight, "1")):
        d = os.path.join(out, "tm-" + key)
        subprocess.run([a.tonemeter, "render", scene_file, "--resolution", "%dx%d" % (WIDTH, HEIGHT),
                        "--spp", str(a.spp), "--emission-scale", scale, "--out", d],
                       check=True, stdout=subprocess.DEVNULL)
        stem = os.path.splitext(os.path.basename(scene_file))[0]
        tm[key] = read_exr(os.path.join(d, stem + ".exr"))
    for name, b in boxes.items():
        print("tonemeter %-30s all %.5g ± %.2g, light alone %.5g ± %.2g, quad alone %.5g ± %.2g (cd/m²)" % (
            name, *region(tm["all"], b), *region(tm["light"], b), *region(tm["emitter"], b)))
    # tonemeter / Cycles per pixel, for each source alone, where that source lights the region.
    rows = [("light alone", "floor at the light's foot"), ("light alone", "floor around the light's foot"),
            ("quad alone", "emitter seen"), ("quad alone", "floor in front of the quad"),
            ("both", "floor around the light's foot"), ("both", "floor in front of the quad")]
    key = {"light alone": "light", "quad alone": "emitter", "both": "all"}
    r = {}
    for src, reg in rows:
        r[src, reg] = pixel_ratio(tm[key[src]], cyc[key[src]], boxes[reg])
        print("tonemeter/Cycles, %-11s %-30s %.4g ± %.2g" % (src + ",", reg + ":", *r[src, reg]))
    # Each renderer against the closed form (systematics: pixel footprint, camera mapping).
    for name in ("floor at the light's foot", "floor around the light's foot"):
        cf = light_closed_form(scene, boxes[name])
        print("light alone, %-30s Cycles / closed form %.4f, tonemeter / (683 × closed form) %.4f" % (
            name + ":", region(cyc["light"], boxes[name])[0] / cf, region(tm["light"], boxes[name])[0] / (683 * cf)))
    lt, et = r["light alone", "floor around the light's foot"], r["quad alone", "emitter seen"]
    f = lt[0] / et[0]
    print("emission factor = (tonemeter/Cycles for the light) / (tonemeter/Cycles for the quad) = %.4g ± %.2g" %
          (f, f * math.hypot(lt[1] / lt[0], et[1] / et[0])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
