"""The two models' layouts in one place: what their states are, which are positions and which
aero lags, what their modes are called and how many there are.

A batch of setups carries its model's layout (``CarBatch.model``). The compiled kernels take the
layout's ``code`` (0 half car, 1 quarter car) and switch on it inside one kernel (so each kernel
compiles once for both); the states' names here generate the state indices of
:mod:`ridecalc.physics.dynamics`, and the integrator's start, the linearisation and the mode
naming read the rest. A new model is a ``Layout`` here, its parameter records in
:mod:`ridecalc.physics.car`, a right-hand side in :mod:`ridecalc.physics.dynamics` and its
quasi-static solve in :mod:`ridecalc.analysis.quasistatic` (``solve_model``).

A tuned mass damper adds its own coordinate (travel relative to the body and its rate) after the
lag states, so that every other state keeps its index: ``Layout.with_mass_damper`` is the model's
layout then, with the same code (the right-hand side reads the damper's states only where the
setup's record has one). A batch takes it when any of its setups has a ``mass_damper`` section.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

HALF_CODE = 0


@dataclass(frozen=True)
class Layout:
    code: int                    # the kernels' model number
    name: str
    positions: tuple[str, ...]   # generalised coordinates: states 0..n-1, their velocities next
    lags: tuple[str, ...]        # aero lag states after the velocities
    modes: tuple[str, ...]       # one oscillatory mode per coordinate (positions, then extras)
    extras: tuple[str, ...] = ()  # a device's own coordinate after the lags: its position, its rate

    @property
    def n_positions(self) -> int:
        return len(self.positions)

    @property
    def n_mechanical(self) -> int:
        """Positions and velocities (the lag states follow)."""
        return 2 * len(self.positions)

    @property
    def n_states(self) -> int:
        return 2 * len(self.positions) + len(self.lags) + len(self.extras)

    @property
    def coordinates(self) -> list[tuple[int, int]]:
        """(position, velocity) state index of every coordinate a mode is named after: the
        positions, then a device's coordinate (the mass damper's travel and its rate)."""
        n = len(self.positions)
        own = [(i, n + i) for i in range(n)]
        if self.extras:
            own.append((self.n_mechanical + len(self.lags), self.n_mechanical + len(self.lags) + 1))
        return own

    @property
    def half(self) -> bool:
        """A half car (with or without a mass damper)."""
        return self.code == HALF_CODE

    def with_mass_damper(self) -> "Layout":
        """The same model with a tuned mass damper's travel and rate after the lag states."""
        return replace(self, name=self.name + " with a mass damper", extras=("mass damper", "mass damper rate"),
                       modes=self.modes + ("mass damper",))

    @property
    def lag_states(self) -> list[int]:
        return list(range(self.n_mechanical, self.n_states))

    @property
    def states(self) -> tuple[str, ...]:
        """Every state's name, in the state vector's order: positions, their rates, lags, extras."""
        return self.positions + tuple(p + " rate" for p in self.positions) + self.lags + self.extras

    def index(self, name: str) -> int:
        return self.states.index(name)


HALF = Layout(HALF_CODE, "half car", ("heave", "pitch", "front axle", "rear axle"), ("front downforce", "rear downforce"),
              ("heave", "pitch", "front hop", "rear hop"))
QUARTER = Layout(1, "quarter car", ("body", "wheel"), ("floor downforce",), ("body", "wheel hop"))
LAYOUTS = (HALF, QUARTER)


def layout(code: int) -> Layout:
    return LAYOUTS[code]
