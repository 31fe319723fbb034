"""What a grid method will hold, estimated from its lattice's shape before anything is
allocated or built, and the bound it is checked against (the methods' ``max_memory_mb``).

The estimate counts the arrays whose size grows with the states (headings x cells): the
belief and its per-update work arrays, the reference table as the update holds it, and
the peak while the table is built (the ray fans, the per-laser-position features and the
per-state table). Arrays of a slice's size or a fixed chunk's (the builders' chunks) are
covered by a fixed allowance, BUILD_CHUNKS. The peak is the belief plus the larger of the
table and its build: the figure a machine must have free. benchmarks/
test_grid_building_benchmark.py compares it with the measured peak of a 40 x 40 m building.
"""

from __future__ import annotations

from dataclasses import dataclass

MIB = 2**20
BUILD_CHUNKS = 256 * MIB  # the table builders' chunked temporaries (4e6 / 3e7-element chunks), at most
DEFAULT_MAX_MEMORY_MB = 2048.0  # the methods' default bound (issue 14 part 10: under 2 GB on a building)


@dataclass(frozen=True)
class MemoryEstimate:
    belief: int  # bytes: the belief and the update's work arrays
    table: int  # the reference table as the update holds it
    build: int | None  # the peak while building the table (None: not known before the scan's beams are)

    @property
    def peak(self) -> int:
        return self.belief + max(self.table, self.build or 0)

    def describe(self) -> str:
        build = "not known before the first scan" if self.build is None else f"{self.build / MIB:.0f} MiB"
        return (f"{self.peak / MIB:.0f} MiB (belief {self.belief / MIB:.0f} MiB, tables {self.table / MIB:.0f} MiB, "
                f"building them {build})")


def sfml_estimate(n_theta: int, cells: int, compared: int, rays_per_block: int | None) -> MemoryEstimate:
    """SFML: float64 belief + validity (bool, twice) + the compared slices' float32
    likelihoods; table: 5 features + the update's 6-row copy, float32; build: the fans
    (n_theta x rays_per_block directions, float32) with the per-laser features, then those
    with the per-state table, then the table with the update's copy."""
    states = n_theta * cells
    belief = 8 * states + 2 * states + 4 * compared * cells
    table = (5 + 6) * 4 * states
    build = None
    if rays_per_block is not None:
        fans = 4 * n_theta * rays_per_block * cells
        build = max(fans + 20 * states, 40 * states, table) + BUILD_CHUNKS
    return MemoryEstimate(belief, table, build)


def basic_estimate(n_theta: int, cells: int, peaks: int, rays_per_block: int | None) -> MemoryEstimate:
    """The basic angle histogram: float64 belief + validity + two float32 likelihood
    arrays over every state; table: int16 bins + float32 lengths per peak, and the
    update's machine-word copy of them; build: the fans, then the per-laser peaks with
    the per-state table."""
    states = n_theta * cells
    belief = 8 * states + 2 * states + 8 * states
    table = (2 + 4 + 8 + 4) * peaks * states
    build = None
    if rays_per_block is not None:
        fans = 4 * n_theta * rays_per_block * cells
        build = max(fans + 6 * peaks * states, 12 * peaks * states, table) + BUILD_CHUNKS
    return MemoryEstimate(belief, table, build)


def markov_estimate(n_headings: int, cells: int, lattice_cells: int, n_directions: int | None) -> MemoryEstimate:
    """Full Markov: float32 belief over the lattice and the update's float32
    log-likelihoods and posterior over the free states; table: uint16 codes per free cell
    and table direction (n_directions = headings x the beams' subdivision)."""
    belief = 4 * n_headings * lattice_cells + 3 * 4 * n_headings * cells
    table = 0 if n_directions is None else 2 * n_directions * cells
    return MemoryEstimate(belief, table, None if n_directions is None else table)


def exceeds(estimate: MemoryEstimate, max_memory_mb: float) -> bool:
    return estimate.peak > max_memory_mb * MIB


def refusal(method: str, estimate: MemoryEstimate, max_memory_mb: float, shape: str) -> str:
    """The message of a refused lattice (for the param_error naming max_memory_mb)."""
    return (f"{method} on {shape} would need {estimate.describe()}, above max_memory_mb = {max_memory_mb:g}: "
            "use a larger cell_size or heading_step_deg, or raise max_memory_mb if the machine has the memory")
