"""The simulated rig: MuJoCo physics of the paper's arm and ball, and a rendered overhead camera."""
