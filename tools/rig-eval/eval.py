#!/usr/bin/env python3
"""How rigmap's mapping does on real third-party rigs, against a plain lookup of bone names.

    tools/rig-eval/eval.py [RIGS_DIR] [--truth FILE] [--anonymous] [--rigmap PATH]

RIGS_DIR (default ../shared/data/gltf/rigs) holds the .glb rigs that FILE (default truth.toml
here; truth_rigify.toml labels Blender's Rigify metarigs, exported by
tools/blender/export_rigify_metarigs.py) labels. `--anonymous` renames every node `b<index>`
before mapping, so the scorer sees topology and geometry only: no side, no part in any name (and
a mapping mirrored as a whole counts as right, since nothing then says which side is the rig's
left). For each
rig, and for the rigs held out and the rest: group precision (of the labelled bones mapped, the
share mapped to their own group: body, arm.L/R, leg.L/R) and coverage (the share of labelled
bones mapped at all). Free bones (heads, tails, fingers...) count in neither; helper bones
count as errors where mapped. The name lookup maps a bone by the words of its name alone, as a
table of human bone names would: arm words (clavicle, shoulder, upperarm, arm, forearm, hand)
to the arm of the name's side, leg words (thigh, upleg, leg, calf, shin, foot) to its leg,
trunk words (hips, pelvis, spine, chest, torso, abdomen, waist, neck) to the body.
"""
import json
import re
import struct
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

here = Path(__file__).resolve().parent
argv = sys.argv[1:]


def option(name, default):
    if name in argv:
        k = argv.index(name)
        value = argv[k + 1]
        del argv[k : k + 2]
        return value
    return default


rigmap = option("--rigmap", "rigmap")
truth_file = Path(option("--truth", str(here / "truth.toml")))
anonymous = "--anonymous" in argv
args = [a for a in argv if not a.startswith("--")]
rigs_dir = Path(args[0]) if args else here.parent.parent.parent / "shared/data/gltf/rigs"
truth = tomllib.loads(truth_file.read_text())
held_out = set(truth.pop("held_out"))


def anonymised(glb, out):
    """A copy of the .glb with every node named b<index>, and the old name of each new one."""
    data = glb.read_bytes()
    length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + length])
    names = {}
    for k, node in enumerate(doc.get("nodes", [])):
        names[f"b{k}"] = node.get("name", f"#{k}")
        node["name"] = f"b{k}"
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    rest = data[20 + length :]
    header = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(text) + len(rest))
    out.write_bytes(header + struct.pack("<II", len(text), 0x4E4F534A) + text + rest)
    return names

GROUP = {"spine": "body", "spine.001": "body", "neck": "body"}


def human_group(bone):
    if bone.startswith(("spine", "neck", "head")):
        return "body"
    side = bone[-1]
    if bone.startswith(("shoulder", "upper_arm", "forearm", "hand")):
        return "arm." + side
    return "leg." + side


def words(name):
    name = name.split(":")[-1]
    return [w.lower() for w in re.findall(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+", name)]


def side_of(name):
    if re.search(r"(\.|_|^)[Ll](\.\d+)?$|^l-|^L_|Left", name):
        return "L"
    if re.search(r"(\.|_|^)[Rr](\.\d+)?$|^r-|^R_|Right", name):
        return "R"
    return None


def lookup(name):
    w = set(words(name))
    s = side_of(name)
    if s and w & {"clavicle", "shoulder", "upperarm", "arm", "forearm", "lowerarm", "hand"}:
        return "arm." + s
    if s and w & {"thigh", "upleg", "upperleg", "leg", "calf", "shin", "lowerleg", "foot"}:
        return "leg." + s
    if not s and w & {"hips", "pelvis", "spine", "chest", "torso", "abdomen", "waist", "neck"}:
        return "body"
    return None


def score(labels, mapped):
    right = wrong = covered = total = 0
    for bone, group in labels.items():
        got = mapped.get(bone)
        if group == "free":
            continue
        if group == "helper":
            wrong += got is not None
            continue
        total += 1
        if got is not None:
            covered += 1
            right += got == group
            wrong += got != group
    return right, wrong, covered, total


def pct(a, b):
    return f"{100 * a / b:.0f}%" if b else "—"


rows = []
sums = {k: [0, 0, 0, 0, 0, 0, 0, 0] for k in ("tuned", "held out")}
for rig, groups in truth.items():
    labels = {b: g for g, bones in groups.items() for b in bones}
    path = rigs_dir / f"{rig}.glb"
    original = {}
    if anonymous:
        path = Path(tempfile.mkdtemp()) / f"{rig}.glb"
        original = anonymised(rigs_dir / f"{rig}.glb", path)
    out = subprocess.run([rigmap, "map", "--json", str(path)], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{rig}: {out.stderr}")
    doc = json.loads(out.stdout)
    named = lambda n: original.get(n, n)
    mapped = {named(p["armature_bone"]): human_group(p["human_bone"]) for p in doc["mapping"]}
    names = {named(b["name"]): lookup(named(b["name"])) for b in doc["armature_bones"]}
    by_name = {b: g for b, g in names.items() if g}
    r = score(labels, mapped)
    if anonymous:
        # Without names the rig's own convention is unknown: +X may be its left (glTF's) or
        # its right (a rig named from the viewer's side). A whole mapping mirrored counts.
        flip = {"arm.L": "arm.R", "arm.R": "arm.L", "leg.L": "leg.R", "leg.R": "leg.L"}
        mirrored = score(labels, {b: flip.get(g, g) for b, g in mapped.items()})
        r = max(r, mirrored, key=lambda t: t[0])
    n = score(labels, by_name)
    kind = "held out" if rig in held_out else "tuned"
    for k in range(4):
        sums[kind][k] += r[k]
        sums[kind][4 + k] += n[k]
    rows.append((rig, kind, r, n))

print("| rig | set | rigmap precision | rigmap coverage | name lookup precision | name lookup coverage |")
print("|---|---|---|---|---|---|")
for rig, kind, r, n in rows:
    print(f"| {rig} | {kind} | {pct(r[0], r[0] + r[1])} | {pct(r[2], r[3])} | {pct(n[0], n[0] + n[1])} | {pct(n[2], n[3])} |")
for kind, s in sums.items():
    print(f"| **all {kind}** | | {pct(s[0], s[0] + s[1])} | {pct(s[2], s[3])} | {pct(s[4], s[4] + s[5])} | {pct(s[6], s[7])} |")
