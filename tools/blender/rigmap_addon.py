"""rigmap's Blender add-on: export an armature for rigmap, watch rigmap drive it live, and see
which human bone drives which bone.

Install: Edit > Preferences > Add-ons > Install..., pick this file, tick "Animation: rigmap".
Blender 3.4 (Debian 12's) and later.

- File > Export > rigmap armature (.toml): the active armature in rigmap's armature format
  (heads, tails and rolls at rest, locked rotation axes, IK locks and limits, rotation modes,
  names as they are), which carries what glTF does not.
- View3D > Sidebar > rigmap > Live preview: listens for rigmap's OSC bone rotations on a UDP
  port and poses the armature as they arrive (a modal timer: Blender's UI is never blocked).
  rigmap's default address template, /rigmap/{armature}/{bone}/{kind}, is what it expects; the
  panel takes another. It listens on 127.0.0.1 unless "Listen on" says otherwise: 0.0.0.0 (or
  this machine's address) previews a rigmap box across the network, whose [[output.osc]] then
  sends to this machine.
- View3D > Sidebar > rigmap > Show mapping: runs `rigmap map --json` on the armature and
  colours each bone by the human limb that drives it.

The functions below the operators (armature_toml, decode, Receiver) work without Blender's UI,
so rigmap's tests drive them from `blender -b --python`.
"""

bl_info = {
    "name": "rigmap",
    "author": "rigmap",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Export > rigmap armature; View3D > Sidebar > rigmap",
    "description": "Export armatures for rigmap, preview rigmap's OSC live, show its mapping",
    "category": "Animation",
}

import json
import math
import os
import re
import socket
import struct
import subprocess
import tempfile

import bpy
from bpy.props import EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper
from mathutils import Euler, Quaternion

EULER_MODES = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}

# A limit range narrower than this is a locked axis.
LOCKED_RANGE_DEG = 0.5


def _q(s):
    """A TOML basic string."""
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _v(v):
    return "[" + ", ".join(repr(round(float(x), 6)) for x in v) + "]"


def bone_motion(pose_bone):
    """(locked axes, {axis: (min_deg, max_deg)}) from the pose bone's rotation locks, IK locks
    and IK limits, in the bone's own axes (rigmap's too)."""
    locked, limits = [], {}
    for k, axis in enumerate("xyz"):
        lock = pose_bone.lock_rotation[k] or getattr(pose_bone, "lock_ik_" + axis)
        if not lock and getattr(pose_bone, "use_ik_limit_" + axis):
            lo = math.degrees(getattr(pose_bone, "ik_min_" + axis))
            hi = math.degrees(getattr(pose_bone, "ik_max_" + axis))
            if hi - lo < LOCKED_RANGE_DEG:
                lock = True
            else:
                limits[axis] = (lo, hi)
        if lock:
            locked.append(axis)
    return locked, limits


def armature_toml(obj):
    """The armature object `obj` as rigmap's armature TOML (Blender's axes: up = "z"), in
    armature space: the object's own transform is left out."""
    if obj is None or obj.type != "ARMATURE":
        raise ValueError("the active object is not an armature")
    out = [
        "# Exported from Blender by rigmap's add-on (tools/blender/rigmap_addon.py).",
        "[armature]",
        "name = " + _q(obj.name),
        'up = "z"',
        "",
    ]
    for bone in obj.data.bones:
        pb = obj.pose.bones[bone.name]
        # Blender's own inverse of its roll construction, from the rest matrix.
        _, roll = bpy.types.Bone.AxisRollFromMatrix(bone.matrix_local.to_3x3())
        out.append("[[armature.bone]]")
        out.append("name = " + _q(bone.name))
        if bone.parent is not None:
            out.append("parent = " + _q(bone.parent.name))
        out.append("head = " + _v(bone.head_local))
        out.append("tail = " + _v(bone.tail_local))
        out.append("roll_deg = %r" % round(math.degrees(roll), 6))
        locked, limits = bone_motion(pb)
        if locked:
            out.append("lock = " + _q("".join(locked)))
        if limits:
            parts = ", ".join("%s = %s" % (a, _v(r)) for a, r in sorted(limits.items()))
            out.append("limits_deg = { " + parts + " }")
        if locked or limits:
            # Said explicitly, so rigmap does not infer free rotation; connected bones do not
            # translate.
            out.append("translate = " + ("false" if bone.use_connect or all(pb.lock_location) else "true"))
        out.append("rotation_mode = " + _q(pb.rotation_mode))
        out.append("")
    return "\n".join(out)


def export(obj, path):
    with open(path, "w", encoding="utf-8") as f:
        f.write(armature_toml(obj))


# --- OSC ----------------------------------------------------------------------------------


def _string(data, at):
    end = data.index(b"\0", at)
    return data[at:end].decode("utf-8", "replace"), (end + 4) & ~3


def decode(data):
    """The messages in an OSC packet, bundles opened: [(address, [args])]. Floats, ints,
    strings and doubles; a malformed packet gives what came before the fault."""
    out = []
    try:
        if data.startswith(b"#bundle\0"):
            at = 16
            while at + 4 <= len(data):
                (n,) = struct.unpack(">i", data[at:at + 4])
                out.extend(decode(data[at + 4:at + 4 + n]))
                at += 4 + n
            return out
        address, at = _string(data, 0)
        tags, at = _string(data, at)
        args = []
        for t in tags[1:]:
            if t == "f":
                args.append(struct.unpack(">f", data[at:at + 4])[0])
                at += 4
            elif t == "i":
                args.append(struct.unpack(">i", data[at:at + 4])[0])
                at += 4
            elif t == "d":
                args.append(struct.unpack(">d", data[at:at + 8])[0])
                at += 8
            elif t == "s":
                s, at = _string(data, at)
                args.append(s)
            else:
                break
        out.append((address, args))
    except (ValueError, struct.error):
        pass
    return out


def _address_part(name):
    """As rigmap writes a name into an address: OSC's reserved characters become _."""
    return re.sub(r"[ #*,/?\[\]{}\x00-\x1f]", "_", name)


class Receiver:
    """rigmap's bone rotations from a UDP port, applied to an armature's pose bones."""

    def __init__(self, port, template="/rigmap/{armature}/{bone}/{kind}", host="127.0.0.1"):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        pattern = re.escape(template)
        for key, rx in (("armature", "(?P<armature>[^/]+)"), ("bone", "(?P<bone>[^/]+)"), ("kind", "(?P<kind>quat|euler)")):
            pattern = pattern.replace(re.escape("{" + key + "}"), rx)
        self.pattern = re.compile("^" + pattern + "$")
        self.messages = 0

    def close(self):
        self.sock.close()

    def poll(self, obj):
        """Applies every datagram waiting; returns how many bone rotations were set."""
        names = {_address_part(b.name): b.name for b in obj.pose.bones}
        applied = 0
        while True:
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            for address, args in decode(data):
                m = self.pattern.match(address)
                if not m:
                    continue
                bone = names.get(m.group("bone"))
                kind = m.groupdict().get("kind") or "quat"
                if bone is None:
                    continue
                if apply(obj.pose.bones[bone], kind, args):
                    applied += 1
        self.messages += applied
        return applied


def apply(pb, kind, args):
    """One rotation, rigmap's way (relative to rest, in the bone's frame: Blender's pose bone
    rotation), in the pose bone's own rotation mode."""
    if kind == "quat" and len(args) == 4:
        q = Quaternion(args)
    elif kind == "euler" and len(args) == 3:
        order = pb.rotation_mode if pb.rotation_mode in EULER_MODES else "XYZ"
        e = Euler([math.radians(a) for a in args], order)
        if pb.rotation_mode in EULER_MODES:
            pb.rotation_euler = e
            return True
        q = e.to_quaternion()
    else:
        return False
    if pb.rotation_mode == "QUATERNION":
        pb.rotation_quaternion = q
    elif pb.rotation_mode == "AXIS_ANGLE":
        axis, angle = q.to_axis_angle()
        pb.rotation_axis_angle = (angle, axis[0], axis[1], axis[2])
    else:
        pb.rotation_euler = q.to_euler(pb.rotation_mode)
    return True


# --- the mapping view ---------------------------------------------------------------------

GROUP_COLOURS = {"body": "THEME09", "arm.L": "THEME01", "arm.R": "THEME04", "leg.L": "THEME03", "leg.R": "THEME06"}


def mapping_of(obj, rigmap="rigmap", skeleton="kinect-v1"):
    """`rigmap map --json` on the armature: {armature bone: (human bone, human group)}."""
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "armature.toml")
        export(obj, path)
        out = subprocess.run([rigmap, "map", "--json", "--skeleton", skeleton, path], capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip() or "rigmap map failed")
    m = json.loads(out.stdout)
    return {p["armature_bone"]: (p["human_bone"], p["human_group"]) for p in m["mapping"]}


def colour_by_mapping(obj, mapping):
    """Colours bones by the human limb driving them: bone groups (Blender 3.x) or bone colours
    (Blender 4)."""
    pose = obj.pose
    groups = {}
    for pb in pose.bones:
        human = mapping.get(pb.name)
        colour = GROUP_COLOURS.get(human[1], "THEME10") if human else "DEFAULT"
        if hasattr(pb, "color"):  # Blender 4.0 and later
            pb.color.palette = colour
            obj.data.bones[pb.name].color.palette = colour
        elif hasattr(pose, "bone_groups"):
            if human is None:
                pb.bone_group = None
                continue
            g = groups.get(human[1])
            if g is None:
                name = "rigmap " + human[1]
                g = pose.bone_groups.get(name) or pose.bone_groups.new(name=name)
                g.color_set = colour
                groups[human[1]] = g
            pb.bone_group = g


# --- UI -----------------------------------------------------------------------------------


class RIGMAP_Preferences(bpy.types.AddonPreferences):
    bl_idname = __name__
    rigmap: StringProperty(name="rigmap program", default="rigmap", subtype="FILE_PATH")

    def draw(self, context):
        self.layout.prop(self, "rigmap")


def _prefs(context):
    addon = context.preferences.addons.get(__name__)
    return addon.preferences if addon else None


class RIGMAP_OT_export(bpy.types.Operator, ExportHelper):
    """Export the active armature in rigmap's armature format"""

    bl_idname = "rigmap.export_armature"
    bl_label = "Export rigmap armature"
    filename_ext = ".toml"
    filter_glob: StringProperty(default="*.toml", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "ARMATURE"

    def execute(self, context):
        export(context.active_object, self.filepath)
        self.report({"INFO"}, "rigmap armature written to " + self.filepath)
        return {"FINISHED"}


class RIGMAP_OT_live_preview(bpy.types.Operator):
    """Pose the active armature from rigmap's OSC bone rotations as they arrive (Esc stops)"""

    bl_idname = "rigmap.live_preview"
    bl_label = "rigmap live preview"

    _timer = None
    _receiver = None
    _obj = None

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "ARMATURE"

    def invoke(self, context, event):
        scene = context.scene
        try:
            self._receiver = Receiver(scene.rigmap_port, scene.rigmap_address,
                                      scene.rigmap_listen or "127.0.0.1")
        except OSError as e:
            self.report({"ERROR"}, "cannot listen on %s port %d: %s"
                        % (scene.rigmap_listen, scene.rigmap_port, e))
            return {"CANCELLED"}
        self._obj = context.active_object
        scene.rigmap_live = True
        self._timer = context.window_manager.event_timer_add(1 / 60, window=context.window)
        context.window_manager.modal_handler_add(self)
        self.report({"INFO"}, "listening for rigmap on port %d (Esc stops)" % scene.rigmap_port)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC" or not context.scene.rigmap_live:
            return self.finish(context)
        if event.type == "TIMER":
            if self._receiver.poll(self._obj) and context.area:
                context.area.tag_redraw()
        return {"PASS_THROUGH"}

    def finish(self, context):
        context.window_manager.event_timer_remove(self._timer)
        self._receiver.close()
        context.scene.rigmap_live = False
        self.report({"INFO"}, "live preview stopped after %d rotations" % self._receiver.messages)
        return {"CANCELLED"}


class RIGMAP_OT_stop_preview(bpy.types.Operator):
    """Stop the live preview"""

    bl_idname = "rigmap.stop_preview"
    bl_label = "Stop live preview"

    def execute(self, context):
        context.scene.rigmap_live = False
        return {"FINISHED"}


class RIGMAP_OT_show_mapping(bpy.types.Operator):
    """Colour the bones by the human limb that drives each (rigmap map --json)"""

    bl_idname = "rigmap.show_mapping"
    bl_label = "Show rigmap's mapping"

    @classmethod
    def poll(cls, context):
        return context.active_object is not None and context.active_object.type == "ARMATURE"

    def execute(self, context):
        prefs = _prefs(context)
        try:
            mapping = mapping_of(context.active_object, prefs.rigmap if prefs else "rigmap", context.scene.rigmap_skeleton)
        except (OSError, RuntimeError, ValueError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        colour_by_mapping(context.active_object, mapping)
        self.report({"INFO"}, "%d bones driven" % len(mapping))
        return {"FINISHED"}


class RIGMAP_PT_panel(bpy.types.Panel):
    bl_label = "rigmap"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "rigmap"

    def draw(self, context):
        scene, layout = context.scene, self.layout
        layout.operator(RIGMAP_OT_export.bl_idname, text="Export armature...")
        box = layout.box()
        box.prop(scene, "rigmap_listen")
        box.prop(scene, "rigmap_port")
        box.prop(scene, "rigmap_address", text="")
        if scene.rigmap_live:
            box.operator(RIGMAP_OT_stop_preview.bl_idname, icon="PAUSE")
        else:
            box.operator(RIGMAP_OT_live_preview.bl_idname, text="Live preview", icon="PLAY")
        box = layout.box()
        box.prop(scene, "rigmap_skeleton", text="")
        box.operator(RIGMAP_OT_show_mapping.bl_idname, text="Show mapping", icon="GROUP_BONE")


def _menu_export(self, context):
    self.layout.operator(RIGMAP_OT_export.bl_idname, text="rigmap armature (.toml)")


CLASSES = (RIGMAP_Preferences, RIGMAP_OT_export, RIGMAP_OT_live_preview, RIGMAP_OT_stop_preview, RIGMAP_OT_show_mapping, RIGMAP_PT_panel)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.TOPBAR_MT_file_export.append(_menu_export)
    bpy.types.Scene.rigmap_port = IntProperty(name="Port", default=9000, min=1, max=65535)
    bpy.types.Scene.rigmap_listen = StringProperty(
        name="Listen on", default="127.0.0.1",
        description="The address to listen on: 0.0.0.0 to preview a rigmap box across the network")
    bpy.types.Scene.rigmap_address = StringProperty(name="Address", default="/rigmap/{armature}/{bone}/{kind}")
    bpy.types.Scene.rigmap_live = bpy.props.BoolProperty(default=False)
    bpy.types.Scene.rigmap_skeleton = EnumProperty(
        name="Skeleton",
        items=[("kinect-v1", "Kinect v1", ""), ("nite", "NiTE (OpenNI2)", ""), ("kinect-v2", "Kinect v2", "")],
        default="kinect-v1",
    )


def unregister():
    bpy.types.TOPBAR_MT_file_export.remove(_menu_export)
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
    for p in ("rigmap_port", "rigmap_listen", "rigmap_address", "rigmap_live", "rigmap_skeleton"):
        delattr(bpy.types.Scene, p)


if __name__ == "__main__":
    register()
