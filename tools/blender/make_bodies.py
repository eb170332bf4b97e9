"""Makes bodies of other builds for `rigmap synth` from Quaternius' Adventurer (CC0): tall,
short, broad, and in loose clothes. Each is the same rig and skin, reshaped in Blender, and
exported as glTF with its skins.

    blender -b --factory-startup --python tools/blender/make_bodies.py -- ADVENTURER.glb OUTDIR

- tall: 1.97 m (the whole figure scaled by 1.06); short: 1.55 m (by 0.83);
- broad: 30% wider and 20% deeper (scaled across and front to back, bones included);
- loose: the clothes stand off the body: every vertex the torso, arms or legs carry moves out
  along its normal by 5 cm (3 cm on the forearms), so sleeves, jacket and trousers hang wide
  of the limbs inside them; head, hands and feet keep their shape.
"""

import os
import sys

import bpy
import numpy

# Blender 3.4's glTF importer still says `numpy.bool`, which numpy 1.24 (Debian bookworm's)
# removed; it meant the builtin.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

VARIANTS = {
    "tall": {"scale": (1.06, 1.06, 1.06)},
    "short": {"scale": (0.83, 0.83, 0.83)},
    # Blender is Z-up: X is across the body, Y front to back.
    "broad": {"scale": (1.30, 1.20, 1.0)},
    "loose": {"inflate": True},
}

# How far each part's clothes stand off, by the bone a vertex follows most (Adventurer's names).
INFLATE_M = {
    "Hips": 0.05, "Abdomen": 0.05, "Torso": 0.05, "Chest": 0.05,
    "Shoulder.L": 0.05, "Shoulder.R": 0.05, "UpperArm.L": 0.05, "UpperArm.R": 0.05,
    "LowerArm.L": 0.03, "LowerArm.R": 0.03,
    "UpperLeg.L": 0.05, "UpperLeg.R": 0.05, "LowerLeg.L": 0.04, "LowerLeg.R": 0.04,
}


def dominant_group(obj, v):
    best, weight = None, 0.0
    for g in v.groups:
        if g.weight > weight:
            best, weight = obj.vertex_groups[g.group].name, g.weight
    return best


def load(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=path)


def reshape(name, spec):
    armature = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    for o in [armature] + meshes:
        o.select_set(True)
    bpy.context.view_layer.objects.active = armature
    # The importer's Y-up to Z-up turn and any unit scale, applied first: from here on every
    # object's own axes are the world's and its units metres.
    bpy.ops.object.transform_apply(location=False, rotation=True, scale=True)
    if "scale" in spec:
        armature.scale = spec["scale"]
        bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    if spec.get("inflate"):
        for o in meshes:
            mesh = o.data
            mesh.calc_normals_split() if hasattr(mesh, "calc_normals_split") else None
            for v in mesh.vertices:
                d = INFLATE_M.get(dominant_group(o, v) or "", 0.0)
                if d:
                    v.co += v.normal * d
    armature.name = f"Adventurer_{name}"


def main():
    args = sys.argv[sys.argv.index("--") + 1:]
    source, out = args[0], args[1]
    os.makedirs(out, exist_ok=True)
    for name, spec in VARIANTS.items():
        load(source)
        reshape(name, spec)
        path = os.path.join(out, f"adventurer_{name}.glb")
        bpy.ops.export_scene.gltf(
            filepath=path,
            export_format="GLB",
            export_skins=True,
            export_animations=False,
            export_apply=False,
        )
        print(f"wrote {path}")


main()
