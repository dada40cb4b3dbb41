"""The diffusion controller: DiT policy on frozen image features + tracked mask + proprioception (paper §4.1)."""
