"""The perception service: box → mask segmentation and mask tracking sessions (paper §4.1: SAM, then Cutie),
with an offline classical default (GrabCut + a colour/motion tracker) and SAM / Cutie backends."""
