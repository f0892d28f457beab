"""The plant: model files, muscles, contact, devices (MuJoCo)."""
