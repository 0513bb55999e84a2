"""Type stubs of the Rust extension `flapscape._core` (see ../src/lib.rs)."""

from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class SpecError(ValueError):
    """A spec, keyword or option that cannot be run; the message names the field, the value and the allowed range."""

_Record = Dict[str, Any]
_TraceColumn = Tuple[str, str, str, npt.NDArray[np.float64]]

def simulate(
    spec_json: str, precision: str, trace: bool
) -> Tuple[Dict[str, Any], Optional[List[_TraceColumn]], str]: ...
def sweep(
    spec_json: str,
    out: Optional[str],
    backend: Optional[str],
    precision: str,
    chunk: int,
    progress: Optional[Callable[[int, int], object]],
) -> Optional[Tuple[_Record, Optional[_Record]]]: ...
def read(path: str, group: str) -> _Record: ...
def groups(path: str) -> List[str]: ...
def reduce_store(path: str, operating_point: Optional[str]) -> None: ...
def reduce_records(
    sweep: _Record, rigid: Optional[_Record], operating_point: Optional[str]
) -> Tuple[_Record, Optional[_Record]]: ...
def parameters() -> str: ...
def plausibility(spec_json: str) -> List[str]: ...
