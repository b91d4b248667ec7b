"""The hot loop: control of the simulated Panda on raw ``mujoco.mj_step`` (no robosuite in the loop)."""

from shopvrb2.sim.controller import OperationalSpaceController, OSCGains

__all__ = ["OSCGains", "OperationalSpaceController"]
