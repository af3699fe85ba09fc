"""The anaesthetist's hand as a PythonFMU Co-Simulation slave.

The same interface and law as the Rust `HandForceController.fmu` (issue 12),
so that a controller FMU from a second toolchain can be coupled to the tongue
(`fmu/Laryngoscopy.fmu`) in fmpy, Ecos and libcosim.

Law:

    e = target_view - view
    v = proportional_gain * e + I                    (unclamped demand)
    u = clamp(v, 0, force_limit)                     (force_demand)
    dI/dt = integral_gain * e, frozen while v is saturated and e pushes it
            further in (v >= force_limit and e > 0, or v <= 0 and e < 0)
    tau dF/dt = u - F with |dF/dt| <= force_rate_limit   (blade_force = F)
    at the start F = I = initial_force; at_force_limit = (v >= force_limit)

Integration, the same as the Rust FMU's (src/controller/mod.rs): inside a
step of length h the view is held; n = ceil(h / 1 ms) equal substeps
dt = h / n, over each, with u from the state at its start: the lag exactly
(F_lag = u + (F - u) exp(-dt / tau); u for tau = 0), then the rate limit
(F += clamp(F_lag - F, -R dt, R dt), F kept in [0, force_limit]), then the
integrator exactly for the held e, stopped at the boundary of the
saturation it moves towards.

pythonfmu 0.7 writes no units; scripts/pythonfmu_controller/build.py adds
them (and the unit definitions) to the built FMU's modelDescription.xml.

Build: /work/main/.venv/bin/python scripts/pythonfmu_controller/build.py
(it runs `pythonfmu build -f scripts/pythonfmu_controller/hand_force_controller.py
-d fmu/` and patches the units), giving fmu/PyHandForceController.fmu.
"""

import math

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

# Largest internal substep, s.
MAX_SUBSTEP = 1e-3


class PyHandForceController(Fmi2Slave):
    author = "laryngoscopy project"
    description = (
        "Anaesthetist's hand: PI force demand on the view error with conditional "
        "integration, first-order neuromuscular lag with a rate limit (PythonFMU "
        "twin of HandForceController.fmu)"
    )

    # Units of the variables, for scripts/pythonfmu_controller/build.py.
    UNITS = {
        "view": "m",
        "blade_force": "N",
        "force_demand": "N",
        "view_error": "m",
        "target_view": "m",
        "proportional_gain": "N/m",
        "integral_gain": "N/(m.s)",
        "force_limit": "N",
        "force_rate_limit": "N/s",
        "neuromuscular_time_constant": "s",
        "initial_force": "N",
    }

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # Input.
        self.view = 0.0
        # Parameters (start values of the Rust FMU's interface).
        self.target_view = 0.016
        self.proportional_gain = 800.0
        self.integral_gain = 1200.0
        self.force_limit = 52.0
        self.force_rate_limit = 10.0
        self.neuromuscular_time_constant = 0.1
        self.initial_force = 0.0
        # Outputs.
        self.blade_force = 0.0
        self.force_demand = 0.0
        self.view_error = 0.0
        self.at_force_limit = False
        # State: the integrator I, N (F is self.blade_force).
        self._integral = 0.0

        self.register_variable(
            Real("view", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                 description="View of the vocal cords, m (the tongue's output)")
        )
        for name, desc in [
            ("blade_force", "Hand (blade) force F, N"),
            ("force_demand", "Force demand u = clamp(Kp e + I, 0, force_limit), N"),
            ("view_error", "View error e = target_view - view, m"),
        ]:
            self.register_variable(
                Real(name, causality=Fmi2Causality.output,
                     variability=Fmi2Variability.continuous, description=desc)
            )
        self.register_variable(
            Boolean("at_force_limit", causality=Fmi2Causality.output,
                    variability=Fmi2Variability.discrete,
                    description="The demand is at force_limit")
        )
        # Variabilities as in the Rust FMU: the target and the gains tunable.
        for name, desc, var in [
            ("target_view", "Target view, m", Fmi2Variability.tunable),
            ("proportional_gain", "Proportional gain Kp, N/m", Fmi2Variability.tunable),
            ("integral_gain", "Integral gain Ki, N/(m s)", Fmi2Variability.tunable),
            ("force_limit", "Largest hand force, N", Fmi2Variability.fixed),
            ("force_rate_limit", "Largest |dF/dt|, N/s", Fmi2Variability.fixed),
            ("neuromuscular_time_constant",
             "Time constant tau of the neuromuscular lag, s (0: F follows u at the rate limit)",
             Fmi2Variability.fixed),
            ("initial_force", "Hand force and integrator at the start, N", Fmi2Variability.fixed),
        ]:
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=var,
                     description=desc)
            )

    # -- the law -----------------------------------------------------------

    def _update_outputs(self):
        e = self.target_view - self.view
        v = self.proportional_gain * e + self._integral
        self.view_error = e
        self.force_demand = min(max(v, 0.0), self.force_limit)
        self.at_force_limit = bool(v >= self.force_limit)

    def exit_initialization_mode(self):
        self._integral = float(self.initial_force)
        self.blade_force = float(self.initial_force)
        self._update_outputs()

    def _substep(self, e, dt):
        limit = self.force_limit
        kp = self.proportional_gain
        i = self._integral
        v = kp * e + i
        u = min(max(v, 0.0), limit)
        # 1. the lag, exactly for the held demand
        tau = self.neuromuscular_time_constant
        f = self.blade_force
        lagged = u + (f - u) * math.exp(-dt / tau) if tau > 0.0 else u
        # 2. the rate limit
        dmax = self.force_rate_limit * dt
        self.blade_force = min(max(f + min(max(lagged - f, -dmax), dmax), 0.0), limit)
        # 3. the integrator, conditional, stopped at the saturation boundary
        di = self.integral_gain * e * dt
        if e > 0.0:
            self._integral = i if v >= limit else min(i + di, limit - kp * e)
        elif e < 0.0:
            self._integral = i if v <= 0.0 else max(i + di, -kp * e)

    def do_step(self, current_time, step_size):
        if step_size > 0.0:
            n = max(1, math.ceil((step_size / MAX_SUBSTEP) * (1.0 - 1e-12)))
            dt = step_size / n
            e = self.target_view - self.view  # held over the step
            for _ in range(n):
                self._substep(e, dt)
        self._update_outputs()
        return True
