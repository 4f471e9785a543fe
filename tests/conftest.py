"""Test-wide settings: one torch thread per test process.

pytest-xdist runs two processes on two cores; more threads than cores make OpenMP spin and slow
everything down many times over.
"""

import torch

torch.set_num_threads(1)
