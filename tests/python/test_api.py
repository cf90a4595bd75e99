"""The Python API against the CLI (same bytes, same reports) and the low-level Scene/Solver."""
import json
import os
import pathlib
import subprocess

import gemmi
import numpy as np
import pytest
from scipy.spatial import cKDTree

import declash
from conftest import skip_unless_ci

VESICLE = dict(radius=35, max_iterations=12, seed=3)  # a small vesicle, a few solver steps
VESICLE_ARGS = ["--radius", "35", "--max-iterations", "12", "--seed", "3"]


def test_vesicle_bytes_equal_cli(cli, tmp_path):
    by_cli, by_python = tmp_path / "cli.cif", tmp_path / "py.cif"
    rc = subprocess.run([cli, "vesicle", *VESICLE_ARGS, "--threads", "2", "-q", "-o", str(by_cli),
                         "--report", str(tmp_path / "cli.json")]).returncode
    assert rc in (0, 1)  # 1: not converged within the cap, still written
    structure, report = declash.vesicle(**VESICLE, threads=1, output=by_python,
                                        report=tmp_path / "py.json", return_report=True)
    assert by_python.read_bytes() == by_cli.read_bytes()  # 1 or 2 threads: the same bytes
    assert isinstance(structure, gemmi.Structure)
    assert structure[0].count_atom_sites() == report["atoms"]
    cli_report = json.loads((tmp_path / "cli.json").read_text())
    for key in ("atoms", "molecules", "iterations", "clashes_remaining", "colliding_molecules", "vesicle"):
        assert report[key] == cli_report[key], key
    with pytest.raises(RuntimeError, match="exists"):
        declash.vesicle(**VESICLE, output=by_python)  # no overwrite without overwrite=True


def test_vesicle_placement_equals_cli(cli, tmp_path):
    by_cli, by_python = tmp_path / "cli.cif", tmp_path / "py.cif"
    rc = subprocess.run([cli, "vesicle", *VESICLE_ARGS, "--placement", "random", "-q", "-o", str(by_cli)]).returncode
    assert rc in (0, 1)
    _, report = declash.vesicle(**VESICLE, placement="random", output=by_python, return_report=True)
    assert by_python.read_bytes() == by_cli.read_bytes()
    assert report["vesicle"]["placement"] == "random"
    spiral = tmp_path / "spiral.cif"
    declash.vesicle(**VESICLE, output=spiral)  # the default: another start, so another file
    assert spiral.read_bytes() != by_python.read_bytes()
    with pytest.raises(ValueError, match="placement"):
        declash.vesicle(radius=35, placement="grid")


def test_vesicle_bad_input():
    with pytest.raises(ValueError, match="apl"):
        declash.vesicle(radius=35, apl=1.0)
    with pytest.raises(ValueError, match="lipids or atoms"):
        declash.vesicle(lipids=10, atoms=100)
    with pytest.raises(ValueError, match="force=True|cannot hold"):
        declash.vesicle(lipids=20)


def inter_chain_min_distance(structure):
    xyz, chain = [], []
    for c, ch in enumerate(structure[0]):
        for res in ch:
            for atom in res:
                xyz.append(atom.pos.tolist())
                chain.append(c)
    xyz, chain = np.array(xyz), np.array(chain)
    pairs = cKDTree(xyz).query_pairs(4.0, output_type="ndarray")
    pairs = pairs[chain[pairs[:, 0]] != chain[pairs[:, 1]]]
    if len(pairs) == 0:
        return np.inf
    return np.linalg.norm(xyz[pairs[:, 0]] - xyz[pairs[:, 1]], axis=1).min()


def test_resolve_removes_clashes(crowded_pdb, tmp_path):
    before = gemmi.read_structure(str(crowded_pdb))
    assert inter_chain_min_distance(before) < 1.0
    out = tmp_path / "resolved.pdb"
    structure, report = declash.resolve(str(crowded_pdb), rigid="chain", radii="uniform", tolerance=2.0,
                                        output=out, threads=2)
    assert report["clash_free"] and report["clashes_before"]["pairs"] > 100
    assert inter_chain_min_distance(structure) >= 2.0  # scipy agrees: no pair of chains < 2 Å
    assert inter_chain_min_distance(gemmi.read_structure(str(out))) >= 2.0
    # A gemmi.Structure in gives the same coordinates (as mmCIF text).
    again, report2 = declash.resolve(before, rigid="chain", radii="uniform", tolerance=2.0, threads=1)
    assert report2["clash_free"] and report2["input"].startswith("<gemmi.Structure")
    a = np.array([at.pos.tolist() for r in structure[0].all() for at in [r.atom]])
    b = np.array([at.pos.tolist() for r in again[0].all() for at in [r.atom]])
    assert np.allclose(a, b, atol=1.5e-3)


def test_resolve_report_equals_cli(cli, crowded_pdb, tmp_path):
    subprocess.run([cli, "resolve", str(crowded_pdb), "-o", str(tmp_path / "cli.cif"), "--rigid", "chain",
                    "--report", str(tmp_path / "cli.json"), "--threads", "2", "-q"], check=True,
                   capture_output=True)
    _, report = declash.resolve(str(crowded_pdb), rigid="chain", output=tmp_path / "py.cif", threads=2)
    assert (tmp_path / "py.cif").read_bytes() == (tmp_path / "cli.cif").read_bytes()
    cli_report = json.loads((tmp_path / "cli.json").read_text())
    for d in (report, cli_report):
        del d["seconds"], d["output"]
        for entry in d["iteration_log"]:  # wall time of each step
            del entry["ms"]
    assert report == cli_report


@pytest.mark.parametrize("args", [[], ["--radii", "vdw"], ["--radii", "vdw", "--rigid", "chain", "--tolerance", "0.6"]])
def test_check_equals_cli(cli, crowded_pdb, tmp_path, args):
    subprocess.run([cli, "check", str(crowded_pdb), "--report", str(tmp_path / "c.json"), *args],
                   capture_output=True)
    cli_report = json.loads((tmp_path / "c.json").read_text())
    kwargs = {}
    for flag, value in zip(args[::2], args[1::2]):
        kwargs[flag[2:]] = float(value) if flag == "--tolerance" else value
    report = declash.check(str(crowded_pdb), **kwargs)
    assert report == cli_report
    from_gemmi = declash.check(gemmi.read_structure(str(crowded_pdb)), **kwargs)
    assert from_gemmi["clash_pairs"] == cli_report["clash_pairs"]


def test_check_bad_input(crowded_pdb, tmp_path):
    with pytest.raises(ValueError, match="radii"):
        declash.check(str(crowded_pdb), radii="big")
    with pytest.raises(ValueError, match="tolerance"):
        declash.check(str(crowded_pdb), radii="vdw", tolerance=5.0)
    with pytest.raises(RuntimeError):
        declash.check(str(tmp_path / "missing.pdb"))
    with pytest.raises(ValueError, match="gemmi.Structure"):
        declash.check(42)


# ---- low level ---------------------------------------------------------------------------------

def two_type_scene(n=60, spacing=2.5, seed=0):
    """n rigid 'dimers' and 'trimers' on a crowded lattice."""
    rng = np.random.default_rng(seed)
    dimer = np.array([[-0.8, 0, 0], [0.8, 0, 0]], dtype=np.float32)
    trimer = np.array([[0, 0.9, 0], [-0.8, -0.45, 0], [0.8, -0.45, 0]], dtype=np.float32)
    side = int(np.ceil(n ** (1 / 3)))
    grid = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)[:n]
    positions = (grid * spacing).astype(np.float32)
    q = rng.normal(size=(n, 4)).astype(np.float32)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return declash.Scene([dimer, trimer], np.arange(n) % 2, positions, q)


def test_scene_views_are_zero_copy():
    scene = two_type_scene()
    view = scene.positions
    assert view.shape == (60, 3) and view.dtype == np.float32 and not view.flags["OWNDATA"]
    assert scene.orientations_xyzw.shape == (60, 4)
    q_wxyz = scene.orientations_wxyz()
    assert np.allclose(scene.orientations_xyzw, q_wxyz[:, [1, 2, 3, 0]])
    view[5] = [100.0, 200.0, 300.0]
    assert np.array_equal(scene.positions[5], [100, 200, 300])  # the C++ molecule changed
    coords = scene.world_coordinates()
    atoms_of_5 = coords[scene.molecule_of_atom() == 5]
    assert np.allclose(atoms_of_5.mean(axis=0), [100, 200, 300], atol=1e-4)
    del scene
    assert np.array_equal(view[5], [100, 200, 300])  # the view keeps the Scene alive


def test_solver_sees_numpy_changes():
    scene = two_type_scene(n=8, spacing=10.0)  # far apart: at rest
    solver = declash.Solver(scene, contact_distance=2.0, threads=1)
    assert solver.step()["resting"]
    scene.positions[1] = scene.positions[0] + np.float32(0.3)  # now molecules 0 and 1 overlap
    status = solver.step()
    assert status["colliding_molecules"] == 2 and not status["resting"]
    assert solver.colliding()[[0, 1]].tolist() == [1, 1]


def test_solver_step_and_run():
    scene = two_type_scene()
    solver = declash.Solver(scene, contact_distance=2.0, threads=2, max_iterations=500)
    first = solver.step()
    assert first["iteration"] == 1 and first["colliding_molecules"] > 0
    seen = []
    result = solver.run(callback=lambda status, seconds: seen.append(status["iteration"]))
    assert result["converged"] and result["final_status"]["resting"]
    # one call per step; the last step measured the rest and moved nothing (not an iteration)
    assert len(seen) == result["iterations"] + 1 and seen == sorted(seen)
    xyz, body = solver.world_coordinates(), scene.molecule_of_atom()
    pairs = declash.neighbours(xyz, 2.0, groups=body)
    assert len(pairs) == 0  # clash-free, by an independent count
    profile = solver.profile()
    assert set(profile) == {"last", "total", "per_iteration"}
    assert {"transform", "contacts", "integrate", "total"} <= set(profile["total"])
    assert profile["total"]["total"] > 0


def test_run_fixed_steps_and_callback_stop():
    solver = declash.Solver(two_type_scene(), threads=1)
    assert solver.run(until_rest=False, max_iterations=3)["iterations"] == 3
    result = solver.run(callback=lambda status, seconds: status["iteration"] < 5)
    assert solver.iterations == 5 and result["iterations"] == 2


def test_run_interrupt_leaves_scene_valid():
    scene = two_type_scene()
    solver = declash.Solver(scene, threads=1)

    def interrupt(status, seconds):
        if status["iteration"] == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        solver.run(callback=interrupt)
    assert solver.iterations == 2 and np.all(np.isfinite(scene.positions))
    assert solver.run()["converged"]  # and it carries on from there


def test_scene_bad_input_raises_value_error():
    atoms = [np.zeros((2, 3), np.float32)]
    ok = dict(types=atoms, type=[0], positions=[[0, 0, 0]], orientations=[[1, 0, 0, 0]])
    declash.Scene(**ok)
    for change, message in [
        (dict(positions=[[0, 0, np.nan]]), "finite"),
        (dict(orientations=[[np.nan, 0, 0, 0]]), "finite"),
        (dict(positions=np.zeros((1, 2))), r"\(n, 3\)"),
        (dict(orientations=np.zeros((1, 3))), r"\(n, 4\)"),
        (dict(orientations=[[0, 0, 0, 0]]), "zero quaternion"),
        (dict(type=[], positions=np.zeros((0, 3)), orientations=np.zeros((0, 4))), "at least one molecule"),
        (dict(types=[]), "at least one molecule type"),
        (dict(types=[np.zeros((0, 3))]), "no atoms"),
        (dict(type=[3]), "not a type index"),
        (dict(positions=np.zeros((2, 3))), "one row per molecule"),
    ]:
        with pytest.raises(ValueError, match=message):
            declash.Scene(**{**ok, **change})
    scene = declash.Scene(**ok)
    with pytest.raises(ValueError, match="contact_distance"):
        declash.Solver(scene, contact_distance=-1.0)
    with pytest.raises(ValueError, match="unknown|bogus"):
        declash.Solver(scene, bogus=1)
    solver = declash.Solver(scene)
    scene.positions[0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        solver.step()


def test_ctrl_c_stops_run_after_a_step(tmp_path):
    """A real SIGINT during Solver.run: KeyboardInterrupt after the current step, scene valid."""
    import signal
    import sys
    script = tmp_path / "run.py"
    script.write_text(
        "import sys, numpy as np, declash\n"
        "from test_api import two_type_scene\n"
        "scene = two_type_scene(n=4000, spacing=1.0)\n"
        "solver = declash.Solver(scene, threads=1, max_iterations=1000000)\n"
        "def started(status, seconds):\n"
        "    if status['iteration'] == 1: print('running', flush=True)\n"
        "try:\n"
        "    solver.run(callback=started)\n"
        "except KeyboardInterrupt:\n"
        "    ok = bool(np.all(np.isfinite(scene.positions))) and solver.iterations > 0\n"
        "    solver.step(move=False)\n"
        "    print('interrupted', solver.iterations, ok, flush=True)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.dirname(__file__), os.environ.get("PYTHONPATH", "")]))
    child = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, env=env)
    assert child.stdout.readline().strip() == "running"
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=60)
    words = out.split()
    assert child.returncode == 0 and words[0] == "interrupted" and words[2] == "True", out


SUITE = pathlib.Path(__file__).resolve().parents[3] / "shared" / "packmol-suite"


def test_pack_bytes_equal_cli_and_pass_packmols_test(cli, tmp_path, monkeypatch):
    """declash.pack on a Packmol input writes the CLI's bytes, and fails like the CLI."""
    if not (SUITE / "input_files").is_dir():
        skip_unless_ci(f"{SUITE} is absent")
    monkeypatch.chdir(SUITE)  # the suite's paths are relative to its folder, as Packmol runs them
    by_cli, by_python = tmp_path / "cli.pdb", tmp_path / "py.pdb"
    subprocess.run([cli, "pack", "input_files/mixture_pbc.inp", "-q", "--threads", "2", "-o", str(by_cli)], check=True)
    structure, report = declash.pack("input_files/mixture_pbc.inp", output=by_python, threads=1)
    assert by_python.read_bytes() == by_cli.read_bytes()
    assert report["success"] is True and report["periodic"] is True
    assert structure[0].count_atom_sites() == report["atoms"] == 3900
    assert structure.cell.a == pytest.approx(40.0)
    # The input given as text; a failing input returns success False and writes OUTPUT_FORCED.
    text = (SUITE / "input_files" / "water_box_failed.inp").read_text()
    _, failed = declash.pack(text, output=tmp_path / "f.pdb")
    assert failed["success"] is False
    assert (tmp_path / "f.pdb_FORCED").exists() and not (tmp_path / "f.pdb").exists()
    with pytest.raises(RuntimeError, match="line 2: unknown keyword"):
        declash.pack("output o.pdb\nfrobnicate 1\nstructure w.pdb\n number 1\n inside box 0 0 0 9 9 9\nend structure\n")


def test_pack_pose_trial_options_equal_cli(cli, tmp_path, monkeypatch):
    """trials and trial_interval reach the solver as the CLI's --trials and --trial-interval."""
    if not (SUITE / "input_files").is_dir():
        skip_unless_ci(f"{SUITE} is absent")
    monkeypatch.chdir(SUITE)
    by_cli, by_python = tmp_path / "cli.pdb", tmp_path / "py.pdb"
    subprocess.run([cli, "pack", "input_files/mixture_pbc.inp", "-q", "--threads", "2", "-o", str(by_cli),
                    "--trials", "4", "--trial-interval", "5", "--stall", "300"], check=True)
    _, report = declash.pack("input_files/mixture_pbc.inp", output=by_python, threads=1, trials=4,
                             trial_interval=5, stall=300)
    assert by_python.read_bytes() == by_cli.read_bytes()
    assert report["success"] is True
    for bad, message in [(dict(trials=0), "trials"), (dict(trial_interval=-1), "trial_interval"),
                         (dict(threads=-1), "threads")]:
        with pytest.raises(ValueError, match=message):
            declash.pack("input_files/mixture_pbc.inp", **bad)
    with pytest.raises(ValueError, match="named for two outputs"):
        declash.pack("input_files/mixture_pbc.inp", output=tmp_path / "same.pdb", report=tmp_path / "same.pdb")


def test_pack_restart_to_equals_cli(cli, tmp_path):
    """An input with restart_to: declash.pack returns the restart texts the CLI writes, and
    writes them beside the output when output is given."""
    water = SUITE / "structure_files" / "water.pdb"
    if not water.exists():
        skip_unless_ci(f"{water} is absent")
    for where in ("cli", "py"):
        (tmp_path / where).mkdir()
        (tmp_path / where / "in.inp").write_text(
            f"tolerance 2.0\nseed 3\noutput out.pdb\nrestart_to all.restart\nstructure {water}\n  number 50\n"
            f"  inside box 0. 0. 0. 20. 20. 20.\n  restart_to water.restart\nend structure\n")
    subprocess.run([os.path.abspath(cli), "pack", "in.inp", "-q"], check=True, cwd=tmp_path / "cli")
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path / "py")
        _, report = declash.pack("in.inp", output="out.pdb")
    finally:
        os.chdir(cwd)
    assert report["success"] is True
    texts = report["restart_to"]
    assert sorted(texts) == ["all.restart", "water.restart"]
    for name in texts:
        assert texts[name] == (tmp_path / "cli" / name).read_text() == (tmp_path / "py" / name).read_text()
        assert len(texts[name].splitlines()) == 50


def test_resolve_remove_unresolved_equals_cli(cli, crowded_pdb, tmp_path):
    """remove_unresolved reaches resolve as the CLI's --remove-unresolved: the same file, the
    same removed bodies."""
    by_cli, by_python = tmp_path / "cli.pdb", tmp_path / "py.pdb"
    rc = subprocess.run([cli, "resolve", str(crowded_pdb), "-o", str(by_cli), "--rigid", "chain", "--max-iterations", "2",
                         "--remove-unresolved", "--report", str(tmp_path / "cli.json"), "-q"]).returncode
    assert rc == 0
    structure, report = declash.resolve(str(crowded_pdb), rigid="chain", max_iterations=2, remove_unresolved=True,
                                        output=str(by_python))
    assert by_python.read_bytes() == by_cli.read_bytes()
    cli_report = json.loads((tmp_path / "cli.json").read_text())
    assert report["removed"] == cli_report["removed"] and len(report["removed"]) > 0
    assert report["clash_free"] is True
    assert len(structure[0]) == 4 - len(report["removed"])


def test_bilayer_bytes_equal_cli(cli, tmp_path):
    """declash.bilayer writes the CLI's bytes and returns its report."""
    by_cli, by_python = tmp_path / "cli.pdb", tmp_path / "py.pdb"
    rc = subprocess.run([cli, "bilayer", "--size", "40", "--water", "8", "--seed", "2", "--threads", "2", "-q",
                         "-o", str(by_cli), "--report", str(tmp_path / "cli.json")]).returncode
    if rc == 77 or not by_cli.exists():
        skip_unless_ci("declash bilayer could not run here (Debian's POPC patch absent?)")
    assert rc == 0
    structure, report = declash.bilayer(size=40, water=8, seed=2, threads=1, output=by_python,
                                        report=tmp_path / "py.json")
    assert by_python.read_bytes() == by_cli.read_bytes()
    assert report["success"] is True
    assert isinstance(structure, gemmi.Structure) and structure[0].count_atom_sites() == report["atoms"]
    cli_report = json.loads((tmp_path / "cli.json").read_text())
    assert report["bilayer"] == cli_report["bilayer"] and report["atoms"] == cli_report["atoms"]
    # The size as a pair or as the CLI's text: the same bilayer (nothing written without output).
    _, again = declash.bilayer(size=(40, 40), water=8, seed=2)
    assert again["bilayer"] == report["bilayer"]
    _, text_size = declash.bilayer(size="40x40", water=8, seed=2, protein=[])
    assert text_size["bilayer"] == report["bilayer"]


def test_bilayer_vdw_radii():
    """radii="vdw" reaches the build: the report states the rule, and the scale is checked."""
    _, report = declash.bilayer(size=40, water=8, radii="vdw")
    assert report["success"] is True
    assert (report["bilayer"]["radii"], report["bilayer"]["radius_scale"], report["bilayer"]["hydrogen_radius"]) == ("vdw", 0.85, 0.7)
    _, uniform = declash.bilayer(size=40, water=8)
    assert uniform["bilayer"]["radii"] == "uniform" and uniform["bilayer"]["radius_scale"] is None
    with pytest.raises(RuntimeError, match="radius_scale nan: must be between 0.1 and 3"):
        declash.bilayer(size=40, radii="vdw", radius_scale=float("nan"))
    with pytest.raises(RuntimeError, match="radii atom: must be uniform or vdw"):
        declash.bilayer(size=40, radii="atom")


def test_bilayer_bad_input(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # relative paths below: b.pdb and ./b.pdb are one file
    for kwargs, message in [
        (dict(size="40x"), "size 40x: expected X or XxY"),
        (dict(), "give size X\\[xY\\] \\(Å\\) or lipids N"),
        (dict(size=40, lipid="POPC", upper="POPE"), "give lipid for both leaflets"),
        (dict(size=40, lower="POPE"), "lower needs upper"),
        (dict(size=40, trials=0), "trials"),
        (dict(size=40, output=tmp_path / "b.pdb", report=tmp_path / "b.pdb"), "named for two outputs"),
        (dict(size=(40,)), "size must be"),
        (dict(size=40, output="b.pdb", report="./b.pdb"), r"\./b\.pdb is named for two outputs"),
    ]:
        with pytest.raises(ValueError, match=message):
            declash.bilayer(**kwargs)
    with pytest.raises(RuntimeError, match="output .*must end in .pdb, .cif"):
        declash.bilayer(size=40, output=tmp_path / "b.txt")
    with pytest.raises(ValueError, match="written by the command line"):
        declash.bilayer(size=40, output=tmp_path / "b.gro")
    with pytest.raises(TypeError, match="seed"):
        declash.bilayer(size=40, seed="one")
    assert not list(tmp_path.iterdir())  # nothing written


def test_vesicle_protein(cli, tmp_path):
    """protein= reaches the vesicle: the report's copies, each a chain of BPTI's 58 residues in the
    structure, the same bytes as `declash vesicle --protein`; @X,Y is refused."""
    from conftest import DATA
    bpti = DATA / "openmm_bpti.pdb"
    if not bpti.exists():
        skip_unless_ci(f"{bpti} is absent")
    out, by_cli = tmp_path / "py.cif", tmp_path / "cli.cif"
    structure, report = declash.vesicle(lipids=700, seed=2, threads=1, protein=f"{bpti}:2", max_iterations=20,
                                        output=out, return_report=True)
    (protein,) = report["proteins"]
    assert protein["copies"] == 2 and len(protein["lipids_displaced"]) == 2
    chains = [ch for ch in structure[0] if ch[0].name != "POP"]
    assert [len(ch) for ch in chains] == [58, 58]
    subprocess.run([cli, "vesicle", "--lipids", "700", "--seed", "2", "--threads", "2", "--max-iterations", "20",
                    "--protein", f"{bpti}:2", "-q", "-o", str(by_cli)], check=False)
    assert out.read_bytes() == by_cli.read_bytes()
    with pytest.raises(ValueError, match="@X,Y"):
        declash.vesicle(lipids=700, protein=[f"{bpti}@1,2"])


def test_vesicle_water(cli, tmp_path):
    """water= reaches the vesicle: a periodic cubic box of the report's edge holding the
    report's waters, the same bytes as `declash vesicle --water`; bad values are refused first."""
    out, by_cli = tmp_path / "py.cif", tmp_path / "cli.cif"
    structure, report = declash.vesicle(lipids=300, water=4, seed=2, threads=1, output=out, return_report=True)
    w = report["water"]
    assert report["converged"] is True and w["converged"] is True
    assert abs(structure.cell.a - w["box"]) < 1e-3 and structure.cell.a == structure.cell.c
    waters = sum(1 for ch in structure[0] for r in ch if r.name == "HOH")
    assert waters == w["lumen_waters"] + w["outer_waters"] > 0
    subprocess.run([cli, "vesicle", "--lipids", "300", "--water", "4", "--seed", "2", "--threads", "2", "-q",
                    "-o", str(by_cli)], check=True)
    assert out.read_bytes() == by_cli.read_bytes()
    with pytest.raises(ValueError, match="water 1: must be between 3 and 1000"):
        declash.vesicle(lipids=300, water=1)
    with pytest.raises(ValueError, match="water_file needs water"):
        declash.vesicle(lipids=300, water_file="x.pdb")
