"""Actions, exploration schedules, policies and the control loop that runs them on a rig."""
