"""Speaker files for several vocal tracts, built from JD3 with VocalTractLab's anatomy model.

``set_anatomy_from_age`` as shipped in vocaltractlab-cython 0.0.17 deletes every vocal-tract
shape, and ``save_speaker`` writes XML the loader rejects (``<glottis_models`` lacks its ``>``,
anatomy params lack ``unit=``). So, per vocal tract, in a child process (the library segfaults
at exit after the anatomy call):
1. compute the anatomy from age and sex and save it (one child process);
2. repair the XML and re-insert JD3's shapes transformed the way VocalTractLab's
   ``AnatomyParams::adaptArticulation`` does (re-implemented below);
3. in a second child process, load the repaired file and open every vowel whose minimum oral (tongue) area fell below
   ``OPEN_FRACTION`` of JD3's, by small greedy tongue moves (the adapted child /i/ otherwise
   closes completely).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

# Anatomy parameter order of VocalTractLab's AnatomyParams.
LIP_WIDTH, MANDIBLE_HEIGHT, LOWER_MOLARS, UPPER_MOLARS, PALATE_HEIGHT, PALATE_DEPTH = range(6)
HARD_PALATE, SOFT_PALATE, PHARYNX_LENGTH = 6, 7, 8
TRACT_PARAMS = "HX HY JX JA LP LD VS VO TCX TCY TTX TTY TBX TBY TRX TRY TS1 TS2 TS3".split()
UNITS = {"JA": "deg.", "VS": "", "VO": "cm^2"}
VOWEL_SHAPES = "a e i o u E: 2 y I E O U 9 Y @ 6 6_low 6_mid".split()
OPEN_FRACTION = 0.8
_TONGUE = 0  # tube_articulator code of tongue sections


@dataclass(frozen=True)
class VocalTract:
    """One vocal tract: JD3 itself (age None) or JD3 adapted to an age and sex."""

    name: str
    age_months: int | None
    male: bool
    description: str


VOCAL_TRACTS = {
    "jd3": VocalTract("jd3", None, True, "JD3 as shipped (adult male, German)"),
    "m20": VocalTract("m20", 240, True, "adult male, anatomy model at 20 years"),
    "f20": VocalTract("f20", 240, False, "adult female, anatomy model at 20 years"),
    "t14": VocalTract("t14", 168, True, "teenage male, anatomy model at 14 years"),
    "c10": VocalTract("c10", 120, False, "child, anatomy model at 10 years (female)"),
}


class AnatomyError(RuntimeError):
    """A speaker file could not be built."""


def jd3_path() -> str:
    import vocaltractlab_cython as vtl

    return vtl.speaker_path()


def speaker_file(out_dir: Path, tract: str) -> Path:
    """Path of the speaker file of ``tract`` (JD3's own file for jd3)."""
    if tract == "jd3":
        return Path(jd3_path())
    return out_dir / "speakers" / f"{tract}.speaker"


def ensure_speakers(out_dir: Path, tracts: list[str]) -> dict[str, str]:
    """Build missing speaker files (each in its own child process); return name -> sha256."""
    hashes = {}
    for name in tracts:
        path = speaker_file(out_dir, name)
        if not path.exists():
            vt = VOCAL_TRACTS[name]
            path.parent.mkdir(parents=True, exist_ok=True)
            stage = [sys.executable, "-m", "vtlcorpus.anatomy", str(vt.age_months), "m" if vt.male else "f", str(path)]
            for cmd in (stage, [sys.executable, "-m", "vtlcorpus.anatomy", "open", str(path)]):
                res = subprocess.run(cmd, cwd=Path(__file__).resolve().parent.parent, capture_output=True, text=True)
                if res.returncode != 0:
                    raise AnatomyError(f"building speaker {name} failed (rc {res.returncode}): {res.stderr[-2000:]}")
            if not path.exists():
                raise AnatomyError(f"building speaker {name} wrote no {path}")
        hashes[name] = hashlib.sha256(path.read_bytes()).hexdigest()
    return hashes


def _transform_x(x, ref, new):
    if x < 0.0:
        return x * new[SOFT_PALATE] / ref[SOFT_PALATE]
    return x * new[HARD_PALATE] / ref[HARD_PALATE]


def _transform_y(x, y, ref, new):
    t = (x + ref[SOFT_PALATE]) / (ref[SOFT_PALATE] + ref[HARD_PALATE])
    t = min(1.0, max(0.0, t))
    left = new[PALATE_HEIGHT] + (y - ref[PALATE_HEIGHT]) * new[PHARYNX_LENGTH] / ref[PHARYNX_LENGTH]
    front = new[PALATE_HEIGHT] + new[UPPER_MOLARS] + new[LOWER_MOLARS] + new[MANDIBLE_HEIGHT]
    ref_front = ref[PALATE_HEIGHT] + ref[UPPER_MOLARS] + ref[LOWER_MOLARS] + ref[MANDIBLE_HEIGHT]
    right = new[PALATE_HEIGHT] + (y - ref[PALATE_HEIGHT]) * front / ref_front
    return (1.0 - t) * left + t * right


def adapt_articulation(p: dict[str, float], ref, new) -> dict[str, float]:
    """VocalTractLab's AnatomyParams::adaptArticulation on one shape (param name -> value)."""
    height = new[PHARYNX_LENGTH] / ref[PHARYNX_LENGTH]
    width = (new[SOFT_PALATE] + new[HARD_PALATE]) / (ref[SOFT_PALATE] + ref[HARD_PALATE])
    depth = new[PALATE_DEPTH] / ref[PALATE_DEPTH]
    q = dict(p)
    q["HY"] = _transform_y(0.0, p["HY"], ref, new)
    q["JX"] = p["JX"] * width
    q["LD"] = p["LD"] * height
    for xs, ys in (("TCX", "TCY"), ("TTX", "TTY"), ("TBX", "TBY"), ("TRX", "TRY")):
        q[xs] = _transform_x(p[xs], ref, new)
        q[ys] = _transform_y(p[xs], p[ys], ref, new)
    for s in ("TS1", "TS2", "TS3"):
        q[s] = p[s] * depth
    return q


def _repair(saved_xml: str, shapes_xml: str) -> str:
    text = saved_xml.replace("<glottis_models\n", "<glottis_models>\n")

    def add_unit(m):
        line = m.group(0)
        if "unit=" in line:
            return line
        name = m.group(1)
        unit = UNITS.get(name, "cm")
        return line.replace("  min=", f'  unit="{unit}"  min=', 1)

    text = re.sub(r'<param index="\d+"\s+name="(\w+)"[^>]*/>', add_unit, text)
    # The first (vocal tract) <shapes> block is the emptied one.
    text = re.sub(r"<shapes>\s*</shapes>", shapes_xml, text, count=1)
    return text


def _jd3_shapes() -> list[tuple[str, dict[str, float]]]:
    root = ET.parse(jd3_path()).getroot()
    out = []
    for sh in root.find("vocal_tract_model").find("shapes").findall("shape"):
        out.append((sh.get("name"), {p.get("name"): float(p.get("value")) for p in sh.findall("param")}))
    return out


def _shapes_xml(shapes: list[tuple[str, dict[str, float]]]) -> str:
    lines = ["<shapes>"]
    for name, p in shapes:
        lines.append(f'      <shape name="{name}">')
        for k in TRACT_PARAMS:
            lines.append(f'        <param name="{k}" value="{p[k]:.4f}"/>')
        lines.append("      </shape>")
    lines.append("    </shapes>")
    return "\n".join(lines)


def _min_tongue_area(vtl, params: dict[str, float]) -> float:
    import numpy as np

    tp = np.array([params[k] for k in TRACT_PARAMS])
    tube = vtl.tract_state_to_tube_state(tp, fast_calculation=False)
    art = np.asarray(tube["tube_articulator"])
    area = np.asarray(tube["tube_area"])
    sel = area[art == _TONGUE]
    return float(sel.min()) if sel.size else float(area.min())


# Small tongue moves tried when a vowel is over-closed: whichever opens the narrowest tongue
# section most is taken (a palatal /i/ wants the body lower, a pharyngeal /a/ the root forward).
_MOVES = (("TCY", -0.05), ("TCY", 0.05), ("TCX", -0.05), ("TCX", 0.05), ("TRX", 0.05), ("TTY", -0.05), ("TBY", -0.05))


def _hill_climb(vtl, p, target, limits, max_steps=40):
    p = dict(p)
    area = _min_tongue_area(vtl, p)
    steps = 0
    while area < target and steps < max_steps:
        best = None
        for k, d in _MOVES:
            q = dict(p)
            q[k] = min(limits[k][1], max(limits[k][0], q[k] + d))
            a = _min_tongue_area(vtl, q)
            if a > area + 1e-4 and (best is None or a > best[0]):
                best = (a, q)
        if best is None:
            break
        area, p = best
        steps += 1
    return p, steps


def _stage(age_months: int, male: bool, out_path: str) -> None:
    """Child process 1: the anatomy call leaves the library unusable (even _close crashes)."""
    import vocaltractlab_cython as vtl

    jd3 = _jd3_shapes()
    ref = list(vtl.get_anatomy_params())
    vtl.set_anatomy_from_age(age_months, male)
    new = list(vtl.get_anatomy_params())
    tmp = out_path + ".raw"
    vtl.save_speaker(tmp)
    saved = Path(tmp).read_text()
    os.remove(tmp)
    adapted = [(n, adapt_articulation(p, ref, new)) for n, p in jd3]
    Path(out_path + ".saved").write_text(saved)
    Path(out_path + ".stage").write_text(_repair(saved, _shapes_xml(adapted)))
    Path(out_path + ".json").write_text(json.dumps({"anatomy_ref": ref, "anatomy": new}, indent=1))


def _open_vowels(out_path: str) -> None:
    """Child process 2: measure JD3's vowels, load the staged speaker, open over-closed vowels."""
    import vocaltractlab_cython as vtl
    import vocaltractlab_cython.VocalTractLabApi as api

    jd3 = _jd3_shapes()
    ref_area = {n: _min_tongue_area(vtl, p) for n, p in jd3 if n in VOWEL_SHAPES}
    stage = out_path + ".stage"
    root = ET.parse(stage).getroot()
    adapted = [
        (sh.get("name"), {p.get("name"): float(p.get("value")) for p in sh.findall("param")})
        for sh in root.find("vocal_tract_model").find("shapes").findall("shape")
    ]
    api._close()
    api._initialize(stage)
    limits = {i["name"]: (float(i["min"]), float(i["max"])) for i in vtl.get_param_info("tract")}
    report = {}
    final = []
    for n, p in adapted:
        if n in ref_area:
            before = _min_tongue_area(vtl, p)
            p, steps = _hill_climb(vtl, p, OPEN_FRACTION * ref_area[n], limits)
            report[n] = {"ref": ref_area[n], "adapted": before, "final": _min_tongue_area(vtl, p), "steps": steps}
        final.append((n, p))
    saved = Path(out_path + ".saved").read_text()
    Path(out_path + ".tmp").write_text(_repair(saved, _shapes_xml(final)))
    info = json.loads(Path(out_path + ".json").read_text())
    info["vowel_min_area_cm2"] = report
    Path(out_path + ".json").write_text(json.dumps(info, indent=1))
    os.replace(out_path + ".tmp", out_path)
    os.remove(stage)
    os.remove(out_path + ".saved")


if __name__ == "__main__":
    from vtlcorpus.quiet import silence_c_stdout

    silence_c_stdout()
    try:
        if sys.argv[1] == "open":
            _open_vowels(sys.argv[2])
        else:
            _stage(int(sys.argv[1]), sys.argv[2] == "m", sys.argv[3])
    except Exception as e:  # report and skip the library's crashing exit handlers
        sys.stderr.write(f"{type(e).__name__}: {e}\n")
        sys.stderr.flush()
        os._exit(1)
    sys.stderr.flush()
    os._exit(0)
