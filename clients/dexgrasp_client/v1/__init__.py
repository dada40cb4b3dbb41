"""Generated from protos/dexgrasp/v1 by `python protos/generate.py`; do not edit."""
