# Type stubs of fbrl.experiments.
import os
from dataclasses import dataclass
from typing import Any, Sequence, Union

import numpy as np
import numpy.typing as npt

Folder = Union[str, os.PathLike]

def run(domain: Union[str, os.PathLike, None] = None, agent: str | None = None,
        runs: int | None = None, episodes: int | None = None, out: Folder | None = None,
        threads: int = 0, resume: bool = False, progress: bool = True,
        shard: Union[str, tuple[int, int], None] = None, run_limit: int = 0,
        quiet: bool = False, max_total_episodes: float = 1e7,
        **params: Any) -> dict[str, Any]: ...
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
    reinvigoration_records: dict[str, npt.NDArray[Any]]
    reinvigoration_edges: dict[str, npt.NDArray[Any]]
    def reinvigoration_frame(self, edges: bool = False) -> Any: ...
    @property
    def label(self) -> str: ...
    def mean_curve(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

def load(folder: Folder) -> Results: ...
def plot(folders: Union[Folder, Results, Sequence[Union[Folder, Results]]], ax: Any = None,
         labels: Sequence[str] | None = None, window: int = 1, band: bool = True,
         output: Folder | None = None) -> Any: ...
