"""The robot-driver service: a safety layer (limits, speed clamp, watchdog, e-stop, one controller) over a
backend — the MuJoCo emulator here, a hardware adapter on a real robot."""
