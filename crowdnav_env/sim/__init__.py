"""The simulation: the crowd (social force + pymunk), its tape, the batched world, their kernels."""
