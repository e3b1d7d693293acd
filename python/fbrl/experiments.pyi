# Type stubs of fbrl.experiments.
import os
from dataclasses import dataclass
from typing import Any, Sequence, Union

import numpy as np
import numpy.typing as npt

Folder = Union[str, os.PathLike]

def run(domain: str, agent: str, runs: int, episodes: int, out: Folder, threads: int = 0,
        resume: bool = False, progress: bool = True, **params: Any) -> dict[str, Any]: ...
def run_seeds(seed: int, run: int) -> tuple[int, int]: ...

@dataclass
class Results:
    folder: str
    config: dict[str, Any]
    runs: npt.NDArray[np.int64]
    returns: npt.NDArray[np.float64]
    steps: npt.NDArray[np.int64]
    seconds_per_step: npt.NDArray[np.float64]
    reinvigorations: npt.NDArray[np.int64]
    belief_failures: npt.NDArray[np.int64]
    params: dict[str, Any]
    problems: list[str]
    @property
    def label(self) -> str: ...
    def mean_curve(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

def load(folder: Folder) -> Results: ...
def plot(folders: Union[Folder, Results, Sequence[Union[Folder, Results]]], ax: Any = None,
         labels: Sequence[str] | None = None, window: int = 1, band: bool = True,
         output: Folder | None = None) -> Any: ...
