# Type stub of the declash package (python/declash/__init__.py and the compiled _declash).
from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
Status = Dict[str, Any]  # iteration, colliding_molecules, out_of_place, atom_contacts, resting

def vesicle(atoms: Optional[int] = ..., lipids: Optional[int] = ..., radius: Optional[float] = ...,
            lipid: Optional[str] = ..., apl: float = ..., seed: Optional[int] = ..., threads: int = ...,
            output: Optional[_Path] = ..., *, head: Optional[str] = ..., placement: str = ..., conformer_share: float = ..., preset: Optional[_Path] = ...,
            save_preset: Optional[_Path] = ..., max_iterations: Optional[int] = ..., model: Optional[str] = ...,
            contact_distance: Optional[float] = ..., report: Optional[_Path] = ...,
            water: float = ..., salt: float = ..., water_file: Optional[_Path] = ...,
            protein: Union[None, _Path, Sequence[_Path]] = ..., bonds: bool = ...,
            overwrite: bool = ..., force: bool = ..., return_report: bool = ...) -> Any:
    """gemmi.Structure of the resolved vesicle, or (structure, report dict) with return_report=True."""

def resolve(structure_or_path: Any, rigid: str = ..., fixed: Optional[str] = ..., *, leeway: float = ...,
            leeway_angle: float = ..., radii: str = ..., radius_scale: float = ...,
            tolerance: Optional[float] = ..., max_iterations: int = ..., seed: int = ..., threads: int = ...,
            top: int = ..., remove_unresolved: bool = ..., output: Optional[_Path] = ...,
            report: Optional[_Path] = ..., overwrite: bool = ...) -> Tuple[Any, Dict[str, Any]]:
    """(gemmi.Structure with moved coordinates, the CLI's report as a dict)."""

def pack(input: str, output: Optional[_Path] = ..., *, report: Optional[_Path] = ..., threads: int = ...,
         max_iterations: int = ..., stall: int = ..., trial_interval: Optional[int] = ...,
         trials: Optional[int] = ..., remove_unresolved: bool = ...,
         overwrite: bool = ...) -> Tuple[Any, Dict[str, Any]]:
    """(gemmi.Structure, or the xyz text; the CLI's pack report as a dict)."""

def bilayer(size: Union[None, str, float, Tuple[float, float]] = ..., lipid: Optional[str] = ..., *,
            upper: Optional[str] = ..., lower: Optional[str] = ..., lipids: Optional[int] = ...,
            lipids_upper: Optional[int] = ..., lipids_lower: Optional[int] = ..., box: str = ...,
            apl: float = ..., water: float = ..., salt: float = ..., water_file: Optional[_Path] = ...,
            protein: Union[None, _Path, Sequence[_Path]] = ..., fixed_protein: bool = ...,
            tolerance: float = ..., radii: Optional[str] = ..., radius_scale: Optional[float] = ...,
            hydrogen_radius: Optional[float] = ..., leeway: float = ..., leeway_angle: float = ..., gap: float = ...,
            head: Optional[str] = ..., seed: int = ..., output: Optional[_Path] = ...,
            report: Optional[_Path] = ..., threads: int = ..., max_iterations: int = ..., stall: int = ...,
            trial_interval: Optional[int] = ..., trials: Optional[int] = ...,
            remove_unresolved: bool = ..., overwrite: bool = ...) -> Tuple[Any, Dict[str, Any]]:
    """(gemmi.Structure of the bilayer, the CLI's bilayer report as a dict)."""

def check(structure_or_path: Any, radii: str = ..., rigid: str = ..., tolerance: Optional[float] = ..., *,
          radius_scale: float = ..., top: int = ..., threads: int = ..., periodic: bool = ...,
          report: Optional[_Path] = ..., overwrite: bool = ...) -> Dict[str, Any]:
    """The CLI's check report as a dict."""

def neighbours(points: npt.ArrayLike, radius: float, groups: Optional[npt.ArrayLike] = ...,
               box: Optional[npt.ArrayLike] = ..., distances: bool = ...,
               threads: int = ...) -> Union[npt.NDArray[np.int64], Tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]]:
    """(m, 2) int64 pairs i < j closer than radius, sorted; with distances=True also (m,) float64."""

class Scene:
    def __init__(self, types: List[npt.ArrayLike], type: npt.ArrayLike, positions: npt.ArrayLike,
                 orientations: npt.ArrayLike, elements: Optional[Sequence[Sequence[str]]] = ...,
                 names: Optional[Sequence[str]] = ..., centre: Optional[Sequence[float]] = ...) -> None: ...
    @property
    def positions(self) -> npt.NDArray[np.float32]:
        """(n, 3) zero-copy view (Å)."""
    @property
    def orientations_xyzw(self) -> npt.NDArray[np.float32]:
        """(n, 4) zero-copy view, order x, y, z, w."""
    def orientations_wxyz(self) -> npt.NDArray[np.float32]:
        """(n, 4) copy, order w, x, y, z."""
    @property
    def type(self) -> npt.NDArray[np.int64]: ...
    @property
    def molecule_count(self) -> int: ...
    @property
    def atom_count(self) -> int: ...
    def world_coordinates(self) -> npt.NDArray[np.float32]: ...
    def molecule_of_atom(self) -> npt.NDArray[np.int64]: ...

class Solver:
    def __init__(self, scene: Scene, **settings: Any) -> None: ...
    def step(self, move: bool = ...) -> Status: ...
    def run(self, until_rest: bool = ..., max_iterations: Optional[int] = ...,
            callback: Optional[Callable[[Status, float], Optional[bool]]] = ...) -> Dict[str, Any]: ...
    def profile(self) -> Dict[str, Dict[str, float]]:
        """Milliseconds per stage: 'last', 'total', 'per_iteration'."""
    def world_coordinates(self) -> npt.NDArray[np.float32]: ...
    def colliding(self) -> npt.NDArray[np.uint8]: ...
    @property
    def iterations(self) -> int: ...
    @property
    def threads(self) -> int: ...
    def settings(self) -> Dict[str, Any]: ...
