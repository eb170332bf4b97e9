"""Exports Blender's bundled Rigify metarigs as glTF, for an independent check of rigmap's
default weights: the defaults were never tuned on these rigs, and they are not in the tests.

    blender -b --factory-startup --python tools/blender/export_rigify_metarigs.py -- OUTDIR
    for f in OUTDIR/*.glb; do rigmap map "$f"; done
"""

import importlib
import os
import sys

import bpy
from mathutils import Vector

METARIGS = [
    "human", "Basic.basic_human", "Basic.basic_quadruped",
    "Animals.cat", "Animals.horse", "Animals.wolf", "Animals.bird", "Animals.shark",
]


def skin(arm):
    """A triangle per bone, weighted to it, so the exporter writes a skin of every bone."""
    data = arm.data
    verts, faces = [], []
    for b in data.bones:
        c = (b.head_local + b.tail_local) / 2
        k = len(verts)
        verts += [c + Vector((0.01, 0, 0)), c + Vector((0, 0.01, 0)), c + Vector((0, 0, 0.01))]
        faces.append((k, k + 1, k + 2))
    mesh = bpy.data.meshes.new(arm.name + "_mesh")
    mesh.from_pydata(verts, [], faces)
    obj = bpy.data.objects.new(arm.name + "_mesh", mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.parent = arm
    obj.modifiers.new("Armature", "ARMATURE").object = arm
    for i, b in enumerate(data.bones):
        obj.vertex_groups.new(name=b.name).add([3 * i, 3 * i + 1, 3 * i + 2], 1.0, "REPLACE")


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    out = argv[0] if argv else "."
    os.makedirs(out, exist_ok=True)
    for name in METARIGS:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.preferences.addon_enable(module="rigify")
        module = importlib.import_module("rigify.metarigs." + name)
        data = bpy.data.armatures.new("metarig")
        arm = bpy.data.objects.new("metarig", data)
        bpy.context.scene.collection.objects.link(arm)
        bpy.context.view_layer.objects.active = arm
        arm.select_set(True)
        module.create(arm)
        bpy.ops.object.mode_set(mode="OBJECT")
        skin(arm)
        path = os.path.join(out, "rigify_" + name.split(".")[-1] + ".glb")
        bpy.ops.export_scene.gltf(filepath=path, export_format="GLB", export_animations=False)
        print("rigmap metarig:", path, len(data.bones), "bones")


main()
