"""Reads a PNG back with Blender's image loader and reports what is in it (tests/preview.rs).

    blender -b --factory-startup --python png_stats.py -- FILE.png

Prints one line `FLOODSPH-REPORT {json}`: width, height, the colour of the top-left pixel (the
background, since preview.py leaves a margin round the scene), and the fractions of pixels
that are water-blue (blue well above red, and unlike the background) and neutral grey (the
model: channels within 0.06 of each other, not black). Values are the PNG's 8-bit sRGB values
scaled to [0, 1]; no colour management is applied to them.
"""

import json
import sys

import bpy

path = sys.argv[sys.argv.index("--") + 1]
image = bpy.data.images.load(path)
image.colorspace_settings.name = "Non-Color"  # the file's bytes, not linearised
w, h = image.size
n = image.channels
flat = image.pixels[:]
pixels = [tuple(flat[i : i + 3]) for i in range(0, len(flat), n)]
background = pixels[(h - 1) * w]  # Blender's rows run bottom to top: this is the top-left pixel
water = grey = 0
for p in pixels:
    r, g, b = p
    if b - r > 0.3 and max(abs(p[k] - background[k]) for k in range(3)) > 0.1:
        water += 1
    if max(p) - min(p) < 0.06 and max(p) > 0.2:
        grey += 1
report = {
    "width": w,
    "height": h,
    "background": [round(c, 3) for c in background],
    "water": water / len(pixels),
    "grey": grey / len(pixels),
}
print("FLOODSPH-REPORT " + json.dumps(report))
