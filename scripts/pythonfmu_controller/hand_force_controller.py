"""The anaesthetist's hand as a PythonFMU Co-Simulation slave.

The same interface and law as the Rust `HandForceController.fmu` (issue 12),
so that a controller FMU from a second toolchain can be coupled to the tongue
(`fmu/Laryngoscopy.fmu`) in fmpy, Ecos and libcosim.

Law (inside one communication step the input `view` is held, the step is cut
into n = ceil(h / 1 ms) equal substeps of dt = h / n, each integrated by
explicit Euler):

    e = target_view - view
    v = proportional_gain * e + I
    u = clamp(v, 0, force_limit)                     (force_demand)
    dI/dt = integral_gain * e, frozen while v is outside [0, force_limit]
            and e pushes it further out (conditional integration)
    dF/dt = clamp((u - F) / neuromuscular_time_constant,
                  -force_rate_limit, force_rate_limit)  (blade_force = F)

Outputs after a step (and after initialisation) are F, the demand u and
the error e of the held input with the integrator's current value, and
at_force_limit = (u >= force_limit).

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
        self.proportional_gain = 500.0
        self.integral_gain = 250.0
        self.force_limit = 52.0
        self.force_rate_limit = 10.0
        self.neuromuscular_time_constant = 0.1
        self.initial_force = 0.0
        # Outputs.
        self.blade_force = 0.0
        self.force_demand = 0.0
        self.view_error = 0.0
        self.at_force_limit = False
        # State: the integral term, N.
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
        for name, desc, var in [
            ("target_view", "Target view, m", Fmi2Variability.tunable),
            ("proportional_gain", "Proportional gain Kp, N/m", Fmi2Variability.tunable),
            ("integral_gain", "Integral gain Ki, N/(m s)", Fmi2Variability.tunable),
            ("force_limit", "Largest force demand, N", Fmi2Variability.tunable),
            ("force_rate_limit", "Largest |dF/dt|, N/s", Fmi2Variability.tunable),
            ("neuromuscular_time_constant", "Lag tau of the hand force, s",
             Fmi2Variability.tunable),
            ("initial_force", "Hand force at the start time, N", Fmi2Variability.fixed),
        ]:
            self.register_variable(
                Real(name, causality=Fmi2Causality.parameter, variability=var,
                     description=desc)
            )

    # -- the law -----------------------------------------------------------

    def _demand(self, e):
        """(v, u) for the error e and the current integral."""
        v = self.proportional_gain * e + self._integral
        return v, min(max(v, 0.0), self.force_limit)

    def _update_outputs(self):
        e = self.target_view - self.view
        _, u = self._demand(e)
        self.view_error = e
        self.force_demand = u
        self.at_force_limit = bool(u >= self.force_limit)

    def exit_initialization_mode(self):
        self._integral = 0.0
        self.blade_force = float(self.initial_force)
        self._update_outputs()

    def do_step(self, current_time, step_size):
        if step_size <= 0.0:
            self._update_outputs()
            return True
        n = max(1, math.ceil(step_size / MAX_SUBSTEP - 1e-9))
        dt = step_size / n
        tau = self.neuromuscular_time_constant
        rate = self.force_rate_limit
        e = self.target_view - self.view  # held over the step
        F = self.blade_force
        for _ in range(n):
            v, u = self._demand(e)
            frozen = (v > self.force_limit and e > 0.0) or (v < 0.0 and e < 0.0)
            if not frozen:
                self._integral += self.integral_gain * e * dt
            dF = min(max((u - F) / tau, -rate), rate)
            F += dF * dt
        self.blade_force = F
        self._update_outputs()
        return True
