"""Takes the README's screenshot of the add-on: Blender's window with the puppet of
tests/fixtures/blender/addon_test.py coloured by rigmap's mapping, posed by a frame rigmap
sent, and the rigmap panel open in the sidebar.

    blender -b --factory-startup --python tests/fixtures/blender/addon_test.py -- build DIR
    xvfb-run -a -s "-screen 0 1600x900x24" blender --enable-event-simulate DIR/puppet.blend \\
        --python tools/blender/screenshot.py -- RIGMAP OUT.png

RIGMAP is the rigmap program (for the mapping view). Needs a display (Xvfb will do).
"""

import math
import os
import sys

import bpy
from mathutils import Euler

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, here)
args = sys.argv[sys.argv.index("--") + 1:]

import rigmap_addon  # noqa: E402


def setup():
    rigmap_addon.register()
    arm = bpy.data.objects["puppet"]
    arm.show_in_front = True
    arm.data.display_type = "OCTAHEDRAL"
    rigmap_addon.colour_by_mapping(arm, rigmap_addon.mapping_of(arm, args[0], "kinect-v1"))
    # A pose as rigmap sends it: an arm raised, an elbow and a knee bent.
    pose = arm.pose.bones
    pose["upper_arm.L"].rotation_quaternion = (math.cos(0.35), 0, 0, math.sin(0.35))
    pose["upper_arm.R"].rotation_axis_angle = (0.5, 0, 0, -1)
    pose["forearm.L"].rotation_quaternion = (math.cos(0.4), math.sin(0.4), 0, 0)
    pose["thigh.L"].rotation_euler = (-0.5, 0, 0)
    pose["shin.L"].rotation_quaternion = (math.cos(0.5), math.sin(0.5), 0, 0)
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    space = area.spaces.active
    space.show_region_ui = True
    region = next(r for r in area.regions if r.type == "WINDOW")
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.context.view_layer.objects.active = arm
        arm.select_set(True)
        bpy.ops.object.mode_set(mode="POSE")
        bpy.ops.view3d.view_axis(type="FRONT")
    r3d = space.region_3d
    r3d.view_perspective = "PERSP"
    r3d.view_location = (0.0, 0.0, 0.95)
    r3d.view_distance = 3.0
    # A little from the side: turn the front view about Z, then tilt it down.
    r3d.view_rotation = Euler((math.radians(80), 0, math.radians(25))).to_quaternion()
    # Open the sidebar's rigmap tab, as a click would (Blender 3.4 has no API for the tab).
    ui = next(r for r in area.regions if r.type == "UI")
    global tab_click
    tab_click = (ui.x + ui.width - 10, ui.y + ui.height - 250)
    return None


def click():
    window = bpy.context.window_manager.windows[0]
    x, y = tab_click
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)
    return None


def shoot():
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                with bpy.context.temp_override(window=window, area=area):
                    bpy.ops.screen.screenshot_area(filepath=args[1])
                print("screenshot", args[1])
                bpy.ops.wm.quit_blender()
    return None


bpy.app.timers.register(setup, first_interval=0.5)
bpy.app.timers.register(click, first_interval=1.5)
bpy.app.timers.register(shoot, first_interval=3.0)
