"""declash: resolve steric clashes between rigid molecules, from Python.

High level (the CLI's commands, same library code, same results):
    vesicle(...)  -> gemmi.Structure          (declash vesicle)
    resolve(...)  -> (gemmi.Structure, dict)  (declash resolve)
    check(...)    -> dict                     (declash check)
Low level:
    Scene(types, type, positions, orientations)  rigid molecules, zero-copy NumPy views
    Solver(scene, **settings)                    step(), run(), profile()
    neighbours(points, radius, ...)              fixed-radius pair search (exact, sorted)

Structures cross between gemmi and declash as text: a gemmi.Structure given as input is written
to a temporary mmCIF file that declash reads, and results come back as mmCIF/PDB text parsed by
gemmi. That costs a write and a parse (roughly a second per million atoms each way) on top of the
work; pass file paths to skip the input half.

`declash.pack(...)` (Packmol-style packing) is being written on another branch and is not in this
module yet.
"""

from __future__ import annotations

import os
import tempfile
from typing import Any, Dict, Optional, Tuple, Union

from ._declash import Scene, Solver, neighbours
from . import _declash

__all__ = ["vesicle", "resolve", "check", "pack", "Scene", "Solver", "neighbours"]


def _gemmi():
    try:
        import gemmi  # Debian: python3-gemmi
    except ImportError as e:  # pragma: no cover - depends on the machine
        raise ImportError("declash.vesicle/resolve/check return gemmi objects: install python3-gemmi") from e
    return gemmi


def _structure_from_text(text: bytes, fmt: str):
    gemmi = _gemmi()
    if fmt == "pdb":
        return gemmi.read_pdb_string(text.decode())
    doc = gemmi.cif.read_string(text.decode())
    return gemmi.make_structure_from_block(doc.sole_block())


class _InputPath:
    """A path for a structure given as a path or a gemmi.Structure (written to a temporary mmCIF)."""

    def __init__(self, structure_or_path):
        self.temporary = None
        if isinstance(structure_or_path, (str, os.PathLike)):
            self.path = os.fspath(structure_or_path)
            self.label = ""
        elif hasattr(structure_or_path, "make_mmcif_document"):
            handle, self.path = tempfile.mkstemp(suffix=".cif", prefix="declash-")
            os.close(handle)
            self.temporary = self.path
            structure_or_path.make_mmcif_document().write_file(self.path)
            self.label = "<gemmi.Structure %s>" % (structure_or_path.name or "")
        else:
            raise ValueError("expected a file path or a gemmi.Structure, got %s" % type(structure_or_path).__name__)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.temporary:
            os.unlink(self.temporary)


def vesicle(atoms: Optional[int] = None, lipids: Optional[int] = None, radius: Optional[float] = None,
            lipid: Optional[str] = None, apl: float = 65.0, seed: Optional[int] = None, threads: int = 0,
            output: Optional[str] = None, *, head: Optional[str] = None, preset: Optional[str] = None,
            max_iterations: Optional[int] = None, model: Optional[str] = None,
            contact_distance: Optional[float] = None, report: Optional[str] = None,
            overwrite: bool = False, force: bool = False, return_report: bool = False):
    """Build a lipid vesicle, resolve its clashes and return it as a gemmi.Structure (declash vesicle).

    atoms: approximate total atoms; lipids: total lipids (not with atoms); radius: mid-plane
    radius (Å); none of the three: 1,000,000 atoms. lipid: species (NAME, FILE[:RESNAME] or a mix
    "POPC:0.7,DOPC:0.3"; default Debian's POPC patch). apl: area per lipid (Å²). seed: random
    seed (default: the preset's, 1). threads: 0 = all cores. output: also write this mmCIF file
    (.gz ok), byte-identical to `declash vesicle -o` with the same settings. head: head atom name
    (default P); preset: solver preset JSON file; max_iterations, model ("overlap"/"thesis"),
    contact_distance (Å): as the CLI options; report: write the CLI's JSON report there;
    overwrite: replace existing files; force: build even when the lipids do not fit.
    return_report=True returns (structure, report dict) instead.
    Raises ValueError for values out of range or a vesicle that does not fit.
    """
    text, rep = _declash._vesicle(lipid or "", head or "", radius, lipids, atoms, apl, seed,
                                  threads if threads else None, preset or "", max_iterations, model or "",
                                  contact_distance, os.fspath(output) if output else "",
                                  os.fspath(report) if report else "", overwrite, force)
    structure = _structure_from_text(text, "mmcif")
    return (structure, rep) if return_report else structure


def resolve(structure_or_path, rigid: str = "residue", fixed: Optional[str] = None, *, leeway: float = 1.0,
            leeway_angle: float = 10.0, radii: str = "vdw", radius_scale: float = 1.0,
            tolerance: Optional[float] = None, max_iterations: int = 20000, seed: int = 1, threads: int = 0,
            top: int = 10, output: Optional[str] = None, report: Optional[str] = None,
            overwrite: bool = False) -> Tuple[Any, Dict[str, Any]]:
    """Remove clashes between the rigid bodies of a structure (declash resolve).

    structure_or_path: a PDB/mmCIF path (.gz ok) or a gemmi.Structure. rigid: "residue" or
    "chain" bodies; fixed: bodies that never move ("A", "A/12", "A/10-20", comma-separated);
    leeway (Å) / leeway_angle (degrees): how far a body moves before its anchor spring pulls
    back; radii "vdw" (default) or "uniform", radius_scale, tolerance (vdw: overlap allowed,
    default 0.4 Å; uniform: clash distance, default 2.0 Å); output: also write the file (format
    from its extension, as the CLI); report: write the CLI's JSON report.
    Returns (gemmi.Structure with the moved coordinates, report dict with the CLI's report keys).
    """
    with _InputPath(structure_or_path) as source:
        text, fmt, rep = _declash._resolve(source.path, source.label, os.fspath(output) if output else "",
                                           os.fspath(report) if report else "", fixed or "", leeway,
                                           leeway_angle, rigid, radii, radius_scale, tolerance,
                                           max_iterations, seed, threads, top, overwrite)
    return _structure_from_text(text, fmt), rep


def pack(input: str, output: Optional[str] = None, *, report: Optional[str] = None, threads: int = 0,
         max_iterations: int = 0, stall: int = 2000, remove_unresolved: bool = False,
         overwrite: bool = False) -> Tuple[Any, Dict[str, Any]]:
    """Run a Packmol input (declash pack).

    input: the path of a Packmol .inp file, or the input text itself. Structure paths in it are
    opened relative to the working directory (as Packmol does), then to the input file's folder.
    output: write the result there (format from its extension, else the input's filetype); with
    it absent nothing is written and the input's own `output` only sets the format. A packing
    that fails Packmol's success test is written to OUTPUT_FORCED, as the CLI does.
    Returns (gemmi.Structure, or the xyz text for xyz output; report dict with the CLI's keys,
    `success` among them).
    """
    if os.path.isfile(input):
        with open(input, "r", encoding="utf-8", errors="replace") as f:
            text = f.read()
        name, folder = str(input), os.path.dirname(os.path.abspath(input))
    else:
        text, name, folder = input, "<input>", ""
    data, fmt, rep = _declash._pack(text, name, folder, os.fspath(output) if output else "",
                                    os.fspath(report) if report else "", threads, max_iterations, stall,
                                    remove_unresolved, overwrite)
    if fmt == "xyz":
        return data.decode(), rep
    return _structure_from_text(data, fmt), rep


def check(structure_or_path, radii: str = "uniform", rigid: str = "residue",
          tolerance: Optional[float] = None, *, radius_scale: float = 1.0, top: int = 10, threads: int = 0,
          report: Optional[str] = None, overwrite: bool = False) -> Dict[str, Any]:
    """Count clashes between residues (or chains) of a structure (declash check).

    radii: "uniform" (one clash distance, tolerance default 2.0 Å) or "vdw" (clash when
    d < r1 + r2 - tolerance, default 0.4 Å, Bondi radii x radius_scale); rigid: "residue" or
    "chain". Returns the CLI's JSON report as a dict (clash_pairs, min_distance, closest_pairs,
    clashscore, ...); report: also write it to this file.
    """
    with _InputPath(structure_or_path) as source:
        return _declash._check(source.path, source.label, radii, radius_scale, tolerance, rigid, top, threads,
                               os.fspath(report) if report else "", overwrite)
