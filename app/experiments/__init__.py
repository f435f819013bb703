"""The paper's experiment on the simulated rig: runs, the reproduction, figures and CSV files."""
