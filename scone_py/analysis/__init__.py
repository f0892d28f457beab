"""Reading and analysing simulation results: storage files and, later, gait analysis."""
