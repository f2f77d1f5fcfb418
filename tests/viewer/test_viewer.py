#!/usr/bin/env python3
"""crease_view's tests, run by ctest under xvfb-run: test_viewer.py VIEWER SOURCE_DIR WORK_DIR CHECK.

CHECK is one of screenshot, drag, keys, bad-scene, no-display."""
import os
import struct
import subprocess
import sys
import zlib

viewer, source, work, check = sys.argv[1:5]
os.makedirs(work, exist_ok=True)
scenes = os.path.join(source, "tools", "scenes")


def run(*args, display=True):
    cmd = [viewer, *args]
    if display:
        cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x720x24", *cmd]
    env = dict(os.environ)
    if not display:
        env.pop("DISPLAY", None)
        env.pop("WAYLAND_DISPLAY", None)
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)


def read_png(path):
    """(width, height, rows of RGB bytes) of an 8-bit RGB, non-interlaced PNG."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path + ": not a PNG"
    at, idat = 8, b""
    while at < len(data):
        n, kind = struct.unpack(">I4s", data[at:at + 8])
        body = data[at + 8:at + 8 + n]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", body[:10])
            assert (depth, colour) == (8, 2), path + ": not 8-bit RGB"
        elif kind == b"IDAT":
            idat += body
        at += 12 + n
    raw, stride, rows, prev = zlib.decompress(idat), 3 * width, [], bytearray(3 * width)
    for y in range(height):
        kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - 3] if i >= 3 else 0
            b, c = prev[i], prev[i - 3] if i >= 3 else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, rows


def read_obj(path):
    return [tuple(map(float, l.split()[1:4])) for l in open(path) if l.startswith("v ")]


def fail(message):
    print("FAIL:", message)
    sys.exit(1)


if check == "screenshot":
    # The seed experiment after 4 s shows the sheet (cream or blue pixels right of the panel)
    # and the panel (its title bar), and differs from its first frame.
    for frames in (1, 240):
        r = run(os.path.join(scenes, "seed_fold.json"), "--frames", str(frames), "--screenshot",
                os.path.join(work, "seed_%d.png" % frames))
        if r.returncode != 0:
            fail("exit %d: %s" % (r.returncode, r.stderr))
    w, h, last = read_png(os.path.join(work, "seed_240.png"))
    _, _, first = read_png(os.path.join(work, "seed_1.png"))
    if (w, h) != (1280, 720):
        fail("the picture is %d x %d" % (w, h))
    background = last[700][1270 * 3:1271 * 3]
    sheet = sum(1 for y in range(0, h, 4) for x in range(360, w, 4) if last[y][3 * x:3 * x + 3] != background)
    panel = sum(1 for x in range(20, 300) if last[15][3 * x + 2] > last[15][3 * x] + 40)  # the blue title bar
    changed = sum(1 for y in range(0, h, 4) if last[y] != first[y])
    print("sheet pixels %d (of 1 in 16), panel title pixels %d, rows changed %d" % (sheet, panel, changed))
    if sheet < 500 or panel < 200 or changed < 20:
        fail("the picture does not show the sheet and the panel, or did not change")
elif check == "drag":
    # A scripted drag of hang.json's free lower-left corner: the corner ends at the drag's
    # target within a cell (1 cm), the drag moved it several cells, and its neighbours follow.
    script = os.path.join(source, "tests", "viewer", "drag_corner.txt")
    r = run(os.path.join(scenes, "hang.json"), "--frames", "240", "--script", script, "--out", os.path.join(work, "drag"))
    if r.returncode != 0:
        fail("exit %d: %s" % (r.returncode, r.stderr))
    held = [l for l in r.stdout.splitlines() if l.startswith("holding particle")]
    if not held:
        fail("nothing was grabbed: " + r.stdout)
    words = held[0].replace(",", "").split()
    particle = int(words[2].rstrip(":"))
    start, target = tuple(map(float, words[5:8])), tuple(map(float, words[10:13]))
    r = run(os.path.join(scenes, "hang.json"), "--frames", "240", "--out", os.path.join(work, "still"))
    if r.returncode != 0:
        fail("exit %d: %s" % (r.returncode, r.stderr))
    dragged, still = read_obj(os.path.join(work, "drag", "final.obj")), read_obj(os.path.join(work, "still", "final.obj"))
    dist = lambda a, b: sum((x - y) ** 2 for x, y in zip(a, b)) ** 0.5
    off, moved = dist(dragged[particle], target), dist(target, start)
    neighbours = [1, 21, 22]  # the corner's neighbours on the 21 x 21 grid
    follow = min(dist(dragged[i], still[i]) for i in neighbours)
    print("particle %d: %.4f m from the target after a %.4f m drag; neighbours moved at least %.4f m"
          % (particle, off, moved, follow))
    if particle != 0 or off > 0.01 or moved < 0.04 or follow < 0.25 * moved:
        fail("the drag did not move the corner to its target, or the sheet did not follow")
elif check == "bad-scene":
    # A scene that fails to load: its error on stderr, exit 2, and the window still shows it.
    bad = os.path.join(work, "bad.json")
    open(bad, "w").write('{"sheet": {"grid": {"resolution": [1, 5]}}}')
    png = os.path.join(work, "bad.png")
    r = run(bad, "--frames", "2", "--screenshot", png)
    print(r.returncode, r.stderr.strip())
    if r.returncode != 2 or "bad.json" not in r.stderr or not os.path.exists(png):
        fail("a scene that fails to load must exit 2, name the file on stderr and still draw")
    _, _, rows = read_png(png)
    red = sum(1 for y in range(0, 200) for x in range(20, 330) if rows[y][3 * x] > 200 and rows[y][3 * x + 1] < 140)
    if red < 20:
        fail("the window does not show the error (%d red pixels)" % red)
elif check == "keys":
    # Keys and grabs in any order run clean: a box dropped on the seed, a grab, a reset in the
    # middle of it (the old world's handle goes with it), a grab of the new world, a second
    # button during it, and its release.
    script = os.path.join(work, "keys.txt")
    open(script, "w").write("0.3 key B\n0.4 press 800 400\n0.5 move 820 380\n0.6 key R\n"
                            "0.7 press 800 400\n0.8 move 780 420\n0.85 press 700 300\n0.9 release 780 420\n1.0 key F\n")
    r = run(os.path.join(scenes, "seed_fold.json"), "--frames", "120", "--script", script, "--out", os.path.join(work, "keys"))
    print(r.returncode, r.stderr.strip())
    metrics = open(os.path.join(work, "keys", "metrics.json")).read() if r.returncode == 0 else ""
    if r.returncode != 0 or '"finite": true' not in metrics or '"steps": 84' not in metrics:
        fail("keys and grabs must run clean, the reset starting the count again (84 steps after it)")
elif check == "no-display":
    r = run(os.path.join(scenes, "hang.json"), "--frames", "1", display=False)
    print(r.returncode, r.stderr.strip())
    if r.returncode != 2 or "window" not in r.stderr:
        fail("without a display it must exit 2 with a message")
else:
    fail("unknown check " + check)
print("ok")
