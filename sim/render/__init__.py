"""The camera renderer's parts: floor drawing, ground geometry, lighting bake, effects.

``sim.floor``, ``sim.camera`` and ``sim.lighting`` are the public faces; the
modules here are their pure-function internals:

- ``tiles``: tiles, mottle, grout and stains of the bare floor
- ``tape``: exact-width lane tape, wall baseboards, ArUco fiducials
- ``ground``: the image <-> floor homography of a camera mount
- ``illumination``: the world-fixed light field baked into the floor
- ``floor_warp``: the raster -> frame warp with the exposure and white-balance gains
- ``glare``: per-frame reflections of the ceiling lights
- ``effects``: per-frame motion blur, exposure/WB drift, noise
"""
