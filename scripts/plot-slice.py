#!/usr/bin/python3
"""Draws docs/img/default-slice.png: one layer of the default job, as `metamer print` writes it.

Runs `metamer print scenes/default/scene.json --size 20` into a temporary folder of PNG layers,
takes the middle layer and enlarges it by nearest neighbour, 2 × in x and 4 × in y, so that
every J750 voxel (0.0423 × 0.0847 mm) is a 2 × 4 block of pixels with its true aspect. Pixels
keep the material colours of the job (ConfigFile.xml) over a dark green background (the empty
voxels); clear material, whose display colour is nearly transparent (alpha 40), is drawn at
half its colour over that background, so it reads as a pale grey-green, distinct from white,
black and empty.

Needs Debian's Pillow (a dependency of python3-matplotlib):  apt-get install python3-pil
Run from the repository root after building:
    /usr/bin/python3 scripts/plot-slice.py [build/vdbtools/metamer]
"""
import os
import subprocess
import sys
import tempfile

from PIL import Image


def main():
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    metamer = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "build/vdbtools/metamer")
    out = os.path.join(root, "docs", "img", "default-slice.png")
    with tempfile.TemporaryDirectory() as tmp:
        job = os.path.join(tmp, "job")
        subprocess.run([metamer, "print", os.path.join(root, "scenes/default/scene.json"),
                        "--size", "20", "-o", job + "/", "-q"], check=True)
        layers = sorted(int(n[len("slice_"):-len(".png")]) for n in os.listdir(job)
                        if n.startswith("slice_") and n.endswith(".png"))
        middle = layers[len(layers) // 2]
        layer = Image.open(os.path.join(job, "slice_%d.png" % middle)).convert("RGBA")
    background = (40, 80, 50)
    pixels = []
    for r, g, b, a in layer.getdata():
        if a == 0:
            pixels.append(background)
        elif a < 255:  # clear: half its colour over the background
            pixels.append(tuple((c + k) // 2 for c, k in zip((r, g, b), background)))
        else:
            pixels.append((r, g, b))
    picture = Image.new("RGB", layer.size)
    picture.putdata(pixels)
    picture = picture.resize((layer.width * 2, layer.height * 4), Image.NEAREST)
    picture = picture.quantize(colors=16, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    picture.save(out, optimize=True)
    print("%s: layer %d of %d" % (out, middle, len(layers)))


if __name__ == "__main__":
    main()
