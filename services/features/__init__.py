"""The features service: frozen image encoders (DINOv2, or the offline CPU descriptors) as patch tokens."""
