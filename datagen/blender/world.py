"""The world a room's windows look out on: a physical sky texture (``RoomSpec.sky``) or a flat
colour. The sun itself is the room's SUN light; the sky's own sun disc is off so it is not
counted twice."""

from __future__ import annotations

import math

import bpy

from datagen.blender import bpy_helpers as bh
from datagen.spec import RoomSpec

# Blender's sky puts the sun at rotation 0 towards +Y and at 90 deg towards +X (checked by
# rendering its disc into an equirectangular camera); RoomSpec.sky gives the azimuth from +X
# towards +Y, so rotation = 90 deg - azimuth.


def build_world(scene: bpy.types.Scene, room: RoomSpec) -> bpy.types.World:
    world = bpy.data.worlds.new("world")
    tree = world.node_tree
    background = tree.nodes["Background"]
    sky = room.sky
    if sky and sky.get("daylight", 0.0) > 0.5:
        tex = bh.node(tree, "ShaderNodeTexSky", sky_type="SINGLE_SCATTERING")
        tex.sun_disc = False
        tex.sun_elevation = math.radians(sky["sun_elevation_deg"])
        tex.sun_rotation = math.radians(90.0 - sky["sun_azimuth_deg"])
        tex.air_density = sky.get("air_density", 1.0)
        tex.aerosol_density = sky.get("aerosol_density", 1.0)
        tex.ozone_density = sky.get("ozone_density", 1.0)
        tree.links.new(tex.outputs["Color"], background.inputs["Color"])
        background.inputs["Strength"].default_value = sky["strength"]
    else:
        background.inputs["Color"].default_value = (*room.world_color, 1.0)
        background.inputs["Strength"].default_value = room.world_strength
    scene.world = world
    return world
