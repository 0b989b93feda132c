"""pega_core: the pure PEGA firmware — genomes, the operator, tasks, the exchange protocol, the brain.

No I/O, no physics, no message bus.
"""

from .brain import Brain
from .config import BrainConfig
from .genome import Field, Layout, bits_to_str, str_to_bits
from .interface import Action, Command, GenerationRecord, Phase, Quadrant, Sense
from .operator import EVENTS, mutation_probability, pega_step
from .tasks import TASKS, get_task

__all__ = [
    "Action", "Brain", "BrainConfig", "Command", "EVENTS", "Field", "GenerationRecord", "Layout",
    "Phase", "Quadrant", "Sense", "TASKS", "bits_to_str", "get_task", "mutation_probability",
    "pega_step", "str_to_bits",
]
