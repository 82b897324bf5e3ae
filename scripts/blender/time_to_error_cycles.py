"""The Cycles worker of scripts/time_to_error.py (run with a Python that imports bpy).

    python time_to_error_cycles.py '{"glb": ..., "res": [w, h], "depth": D, "guiding": B, "sky": L|null}'

Imports the (Lambertian) glTF with Blender's importer, replaces every material by a
Diffuse BSDF of its base colour, plus a front-only Emission of its emission, sets Cycles up
for an unbiased comparison (CPU, box filter, no clamping, no adaptive sampling, no
denoising, max_bounces = D − 2, persistent data), and then answers one JSON request per
stdin line, {"spp", "seed", "out"}: renders, writes the luminance (top row first) to `out`
as .npy, and prints "@@" + {"seconds"} (the render call's wall time). Lines starting with
"@@" are the protocol; everything else on stdout is Blender's chatter.
"""

import json
import os
import sys
import tempfile
import time

import bpy
import numpy as np

LUMA = (0.212639, 0.71516868, 0.07219232)


def reply(obj):
    sys.stdout.write("@@" + json.dumps(obj) + "\n")
    sys.stdout.flush()


def lambert_materials():
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        nt = mat.node_tree
        p = next((n for n in nt.nodes if n.type == "BSDF_PRINCIPLED"), None)
        if p is None:
            continue
        base = list(p.inputs["Base Color"].default_value)
        emit = list(p.inputs["Emission Color"].default_value)[:3]
        strength = float(p.inputs["Emission Strength"].default_value)
        nt.nodes.clear()
        out = nt.nodes.new("ShaderNodeOutputMaterial")
        diff = nt.nodes.new("ShaderNodeBsdfDiffuse")
        diff.inputs["Color"].default_value = base
        diff.inputs["Roughness"].default_value = 0.0  # Lambert, not Oren–Nayar
        shader = diff.outputs["BSDF"]
        if strength > 0 and max(emit) > 0:
            em = nt.nodes.new("ShaderNodeEmission")
            em.inputs["Color"].default_value = emit + [1.0]
            em.inputs["Strength"].default_value = strength
            # glTF emission is one-sided: the back face emits nothing.
            geo = nt.nodes.new("ShaderNodeNewGeometry")
            black = nt.nodes.new("ShaderNodeEmission")
            black.inputs["Strength"].default_value = 0.0
            mix = nt.nodes.new("ShaderNodeMixShader")
            nt.links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
            nt.links.new(em.outputs["Emission"], mix.inputs[1])
            nt.links.new(black.outputs["Emission"], mix.inputs[2])
            add = nt.nodes.new("ShaderNodeAddShader")
            nt.links.new(diff.outputs["BSDF"], add.inputs[0])
            nt.links.new(mix.outputs["Shader"], add.inputs[1])
            shader = add.outputs["Shader"]
            mat.cycles.emission_sampling = "FRONT"
        nt.links.new(shader, out.inputs["Surface"])


def setup(spec):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=spec["glb"])
    lambert_materials()
    scene = bpy.context.scene
    cams = [o for o in scene.objects if o.type == "CAMERA"]
    if not cams:
        raise SystemExit("the glTF has no camera")
    scene.camera = cams[0]
    world = bpy.data.worlds.new("tte")
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    sky = spec["sky"] or 0.0
    bg.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    bg.inputs["Strength"].default_value = sky
    scene.world = world
    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y = spec["res"]
    r.resolution_percentage = 100
    r.film_transparent = False
    r.use_persistent_data = True  # the BVH survives between renders
    r.threads_mode = "FIXED"
    r.threads = os.cpu_count()
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    c = scene.cycles
    c.device = "CPU"
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.light_sampling_threshold = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    b = max(0, spec["depth"] - 2)
    c.max_bounces = b
    c.diffuse_bounces = b
    c.glossy_bounces = b
    c.transmission_bounces = b
    c.volume_bounces = b
    c.transparent_max_bounces = b
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.use_guiding = bool(spec["guiding"])
    c.use_surface_guiding = True
    c.use_volume_guiding = True
    scene.view_settings.view_transform = "Standard"
    return scene


def render(scene, spp, seed, out, tmp):
    scene.cycles.samples = spp
    scene.cycles.seed = seed
    t0 = time.time()
    bpy.ops.render.render(write_still=False)
    secs = time.time() - t0
    path = os.path.join(tmp, "r.exr")
    bpy.data.images["Render Result"].save_render(path)
    img = bpy.data.images.load(path, check_existing=False)
    img.colorspace_settings.name = "Non-Color"  # the stored numbers, no view transform
    w, h = img.size
    px = np.empty(w * h * img.channels, dtype=np.float32)
    img.pixels.foreach_get(px)
    a = px.reshape(h, w, img.channels)[::-1].astype(np.float64)  # Blender's rows run bottom-up
    bpy.data.images.remove(img)
    y = LUMA[0] * a[..., 0] + LUMA[1] * a[..., 1] + LUMA[2] * a[..., 2]
    np.save(out, y)
    return secs


def main():
    spec = json.loads(sys.argv[-1])
    scene = setup(spec)
    tmp = tempfile.mkdtemp(prefix="tte-cycles-")
    render(scene, 1, 12345, os.path.join(tmp, "warm.npy"), tmp)  # BVH build, kernels
    reply({"version": bpy.app.version_string})
    for line in sys.stdin:
        req = json.loads(line)
        secs = render(scene, req["spp"], req["seed"], req["out"], tmp)
        reply({"seconds": secs})


if __name__ == "__main__":
    main()
