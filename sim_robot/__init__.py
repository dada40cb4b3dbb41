"""The MuJoCo emulator of the DexGraspVLA robot: robot model, scenes as data, success metric, scripted expert.

A library: it imports nothing from `services/`; the robot-driver service wraps it.
"""
