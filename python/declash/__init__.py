"""declash: resolve steric clashes between rigid molecules, from Python.

High level (the CLI's commands, same library code, same results):
    vesicle(...)  -> gemmi.Structure          (declash vesicle)
    resolve(...)  -> (gemmi.Structure, dict)  (declash resolve)
    check(...)    -> dict                     (declash check)
    pack(...)     -> (gemmi.Structure, dict)  (declash pack; xyz output: (text, dict))
    bilayer(...)  -> (gemmi.Structure, dict)  (declash bilayer)
Each takes the options of its CLI command as keywords (dashes as underscores), except the
CLI's progress and printing flags (quiet, profile, plan_only) and vesicle's backend (the module
is built without the GPU backend); report= writes the CLI's JSON report (a dict of it is returned too).
tests/python/test_options.py lists these exclusions and checks the rest against `--help`.
Low level:
    Scene(types, type, positions, orientations)  rigid molecules, zero-copy NumPy views
    Solver(scene, **settings)                    step(), run(), profile()
    neighbours(points, radius, ...)              fixed-radius pair search (exact, sorted)

Structures cross between gemmi and declash as text: a gemmi.Structure given as input is written
to a temporary mmCIF file that declash reads, and results come back as mmCIF/PDB text parsed by
gemmi. That costs a write and a parse (roughly a second per million atoms each way) on top of the
work; pass file paths to skip the input half.
"""

from __future__ import annotations

import os
import tempfile
from typing import Any, Dict, Optional, Sequence, Tuple, Union

from ._declash import Scene, Solver, neighbours
from . import _declash

__all__ = ["vesicle", "resolve", "check", "pack", "bilayer", "Scene", "Solver", "neighbours"]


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


def _keywords(values: Dict[str, Any], *not_options: str) -> Dict[str, Any]:
    """A command's keyword arguments as the dict the compiled command reads into its job struct
    (a value None keeps the job's default, the CLI's); paths become str."""
    return {k: os.fspath(v) if isinstance(v, os.PathLike) else v
            for k, v in values.items() if k not in not_options}


def _protein_keyword(protein, keywords):
    """bilayer's and vesicle's protein=: one spec (str or path) or a list of them, as a list of str."""
    if isinstance(protein, (str, os.PathLike)):
        keywords["protein"] = [os.fspath(protein)]
    elif protein is not None:
        keywords["protein"] = [os.fspath(p) for p in protein]


def vesicle(atoms: Optional[int] = None, lipids: Optional[int] = None, radius: Optional[float] = None,
            lipid: Optional[str] = None, apl: float = 65.0, seed: Optional[int] = None, threads: int = 0,
            output: Optional[str] = None, *, head: Optional[str] = None, placement: str = "spiral",
            conformer_share: float = 0.25,
            preset: Optional[str] = None,
            save_preset: Optional[str] = None, max_iterations: Optional[int] = None, model: Optional[str] = None,
            contact_distance: Optional[float] = None, report: Optional[str] = None,
            water: float = 0.0, salt: float = 0.15, water_file: Optional[str] = None,
            protein: Union[None, str, Sequence[str]] = None, bonds: bool = False,
            overwrite: bool = False, force: bool = False, return_report: bool = False):
    """Build a lipid vesicle, resolve its clashes and return it as a gemmi.Structure (declash vesicle).

    atoms: approximate total atoms; lipids: total lipids (not with atoms); radius: mid-plane
    radius (Å); none of the three: 1,000,000 atoms. lipid: species (NAME, FILE[:RESNAME] or a mix
    "POPC:0.7,DOPC:0.3"; default Debian's POPC patch). apl: area per lipid (Å²). seed: random
    seed (default: the preset's, 1). threads: 0 = all cores. output: also write this mmCIF file
    (.gz ok), byte-identical to `declash vesicle -o` with the same settings. head: head atom name
    (default P); placement: how each leaflet's lipids are laid on its sphere, "spiral" (a
    golden-angle spiral turned at random, the default) or "random" (the thesis's Alg. 4.2
    samples; denser patches, a longer solve); conformer_share: the share of each species'
    conformers the lipids start as, the widest-headed outside, the narrowest inside (1: any);
    preset: solver preset JSON file; save_preset: write the settings used there as a
    preset; max_iterations, model ("overlap"/"thesis"), contact_distance (Å): as the CLI options;
    report: write the CLI's JSON report there; water: Å of water beyond the farthest lipid atom
    (0: none), with the lumen filled too, in a cubic periodic box; salt: NaCl mol/L in it;
    water_file: an equilibrated water box to tile (default OpenMM's tip3p.pdb); protein: one or
    a list of "FILE[:COUNT]" (a PDB in the OPM/PPM orientation, as bilayer's protein), copies
    spread over the vesicle across its bilayer, the lipids in their footprints removed (the
    report's "proteins"); bonds: write each lipid's bonds in the mmCIF's _struct_conn (for
    OpenMM; gemmi reads such a solvated vesicle very slowly); overwrite: replace existing files;
    force: build even when the lipids do not fit.
    return_report=True returns (structure, report dict) instead.
    Raises ValueError for values out of range or a vesicle that does not fit.
    """
    keywords = _keywords(locals(), "return_report")
    _protein_keyword(protein, keywords)
    text, rep = _declash._vesicle(keywords)
    structure = _structure_from_text(text, "mmcif")
    return (structure, rep) if return_report else structure


def resolve(structure_or_path, rigid: str = "residue", fixed: Optional[str] = None, *, leeway: float = 1.0,
            leeway_angle: float = 10.0, radii: str = "vdw", radius_scale: float = 1.0,
            tolerance: Optional[float] = None, max_iterations: int = 20000, seed: int = 1, threads: int = 0,
            top: int = 10, remove_unresolved: bool = False, output: Optional[str] = None,
            report: Optional[str] = None, overwrite: bool = False) -> Tuple[Any, Dict[str, Any]]:
    """Remove clashes between the rigid bodies of a structure (declash resolve).

    structure_or_path: a PDB/mmCIF path (.gz ok) or a gemmi.Structure. rigid: "residue" or
    "chain" bodies; fixed: bodies that never move ("A", "A/12", "A/10-20", comma-separated);
    leeway (Å) / leeway_angle (degrees): how far a body moves before its anchor spring pulls
    back; radii "vdw" (default) or "uniform", radius_scale, tolerance (vdw: overlap allowed,
    default 0.4 Å; uniform: clash distance, default 2.0 Å); top: bodies listed as the largest
    moves in the report; remove_unresolved: if clashes remain, remove the bodies still in clash
    (never fixed ones), the most clashing first (the report's "removed" lists them); output: also
    write the file (format from its extension, as the CLI); report: write the CLI's JSON report.
    Returns (gemmi.Structure with the moved coordinates, report dict with the CLI's report keys).
    """
    keywords = _keywords(locals(), "structure_or_path")
    with _InputPath(structure_or_path) as source:
        text, fmt, rep = _declash._resolve(source.path, source.label, keywords)
    return _structure_from_text(text, fmt), rep


def pack(input: str, output: Optional[str] = None, *, report: Optional[str] = None, threads: int = 0,
         max_iterations: int = 0, stall: int = 2000, trial_interval: Optional[int] = None,
         trials: Optional[int] = None, remove_unresolved: bool = False,
         overwrite: bool = False) -> Tuple[Any, Dict[str, Any]]:
    """Run a Packmol input (declash pack).

    input: the path of a Packmol .inp file, or the input text itself. Structure paths in it are
    opened relative to the working directory (as Packmol does), then to the input file's folder.
    output: write the result there (format from its extension, else the input's filetype); with
    it absent nothing is written and the input's own `output` only sets the format. A packing
    that fails Packmol's success test is written to OUTPUT_FORCED, as the CLI does.
    threads: 0 = all cores (1 below 50,000 atoms); max_iterations: 0 = nloop x maxit of the
    input, else 20000; stall: stop after this many iterations without progress (0: never);
    trial_interval: pose trials every this many iterations (0: none; None: 2); trials: poses
    each jammed molecule tries per round (None: 32); remove_unresolved: if the packing fails,
    remove the molecules still in violation and keep the rest; report: write the CLI's JSON report.
    Returns (gemmi.Structure, or the xyz text for xyz output; report dict with the CLI's keys,
    `success` among them). An input with restart_to gives the restart texts in the dict's
    `restart_to` ({path: text}, Packmol's format); with output given they are also written there.
    """
    keywords = _keywords(locals(), "input")
    if os.path.isfile(input):
        with open(input, "r", encoding="utf-8", errors="replace") as f:
            text = f.read()
        name, folder = str(input), os.path.dirname(os.path.abspath(input))
    else:
        text, name, folder = input, "<input>", ""
    data, fmt, rep = _declash._pack(text, name, folder, keywords)
    if fmt == "xyz":
        return data.decode(), rep
    return _structure_from_text(data, fmt), rep


def bilayer(size: Union[None, str, float, Tuple[float, float]] = None, lipid: Optional[str] = None, *,
            upper: Optional[str] = None, lower: Optional[str] = None, lipids: Optional[int] = None,
            lipids_upper: Optional[int] = None, lipids_lower: Optional[int] = None, box: str = "tiles", apl: float = 65.0, water: float = 0.0, salt: float = 0.15, water_file: Optional[str] = None,
            protein: Union[None, str, Sequence[str]] = None, fixed_protein: bool = False,
            tolerance: float = 1.8, radii: Optional[str] = None, radius_scale: Optional[float] = None,
            hydrogen_radius: Optional[float] = None, leeway: float = 3.0, leeway_angle: float = 25.0, gap: float = 3.0,
            head: Optional[str] = None, seed: int = 1, output: Optional[str] = None,
            report: Optional[str] = None, threads: int = 0, max_iterations: int = 0, stall: int = 2000,
            trial_interval: Optional[int] = None, trials: Optional[int] = None,
            remove_unresolved: bool = False, overwrite: bool = False) -> Tuple[Any, Dict[str, Any]]:
    """Build a planar periodic bilayer, clash-free (declash bilayer).

    size: box edges in the membrane plane (Å): X, (X, Y) or "XxY"; or lipids: lipids in both
    leaflets (ceil(N/2) upper, floor(N/2) lower, a square box); or lipids_upper and
    lipids_lower: each leaflet's exact count (a square box cut from the tiling, each leaflet's
    area per lipid within 2 % of apl). box: "tiles" rounds a box that is not whole tiles of the
    patch to whole tiles, "asked" cuts it from the tiling as asked (docs/bilayer.md, "The box"). lipid: lipids of both leaflets, SPECIES[:FRACTION],... (POPC DPPC
    DOPC POPE DMPC DLPC DLPE or FILE[:RESNAME]; default POPC), or upper and lower for an
    asymmetric bilayer. apl: area per lipid (Å²) outside proteins; water: Å of water beyond each
    leaflet's phosphate plane (0: none); salt: NaCl mol/L plus neutralising ions; water_file: a
    PDB of the water, an equilibrated box (CRYST1, many waters; tiled over the slab) or one
    molecule (counted into it); default OpenMM's tip3p.pdb box; protein: one or a list of
    "FILE[@X,Y[,Z]][:COUNT]" (OPM/PPM orientation); fixed_protein: proteins never move;
    tolerance: minimum distance between molecules (Å); radii: "uniform" (every pair keeps the
    tolerance) or "vdw" (a pair keeps the sum of its radii, at least the tolerance: hydrogens
    hydrogen_radius Å, other atoms radius_scale x Bondi radius); None: the CLI's defaults
    (docs/bilayer.md, "Radii");
    leeway (Å) / leeway_angle (degrees): how
    far a lipid may leave its height / tilt; gap: between the leaflets' chain ends (Å); head:
    head atom name (default P); seed; output: also write it (.pdb with CRYST1 and CONECT, or .cif;
    .gz compresses), byte-identical to `declash bilayer -o`; a build that fails its checks is
    written to OUTPUT_FORCED, as the CLI does; report: write the CLI's JSON report. threads,
    max_iterations (0: 20000), stall, trial_interval, trials, remove_unresolved: as declash.pack.
    Returns (gemmi.Structure, report dict with the CLI's keys, `success` among them).
    Raises ValueError for bad options, RuntimeError for unreadable files.
    """
    keywords = _keywords(locals())
    if isinstance(size, (int, float)):
        keywords["size"] = repr(float(size))
    elif isinstance(size, (tuple, list)):
        if len(size) != 2:
            raise ValueError("size must be X, (X, Y) or 'XxY'")
        keywords["size"] = "%rx%r" % (float(size[0]), float(size[1]))
    _protein_keyword(protein, keywords)
    text, fmt, rep = _declash._bilayer(keywords)
    return _structure_from_text(text, fmt), rep


def check(structure_or_path, radii: str = "uniform", rigid: str = "residue",
          tolerance: Optional[float] = None, *, radius_scale: float = 1.0, top: int = 10, threads: int = 0,
          periodic: bool = False, report: Optional[str] = None, overwrite: bool = False) -> Dict[str, Any]:
    """Count clashes between residues (or chains) of a structure (declash check).

    radii: "uniform" (one clash distance, tolerance default 2.0 Å) or "vdw" (clash when
    d < r1 + r2 - tolerance, default 0.4 Å, Bondi radii x radius_scale); rigid: "residue" or
    "chain"; periodic: distances at the minimum image in the file's unit cell (any angles).
    Returns the CLI's JSON report as a dict (clash_pairs, min_distance, closest_pairs,
    clashscore, ...); report: also write it to this file.
    """
    keywords = _keywords(locals(), "structure_or_path")
    with _InputPath(structure_or_path) as source:
        return _declash._check(source.path, source.label, keywords)
