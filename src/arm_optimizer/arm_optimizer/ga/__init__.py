"""The genetic algorithm of thesis section 3.6.3 (pure numpy, no ROS).

``GAOptions`` / ``GAResult`` (options.py), the binary ``Encoding`` (encoding.py), the genetic
operators (operators.py), the ``LookupTable`` of past performances (lookup.py) and the driver
loop ``GeneticAlgorithm`` (engine.py). The entry point of the optimiser, GA alone or hybrid
GA-SQP, is ``arm_optimizer.hybrid.optimize``.
"""
from .encoding import Encoding, bits_for_resolution, resolution_for_bits
from .engine import CostEvaluator, EvaluationBatch, GeneticAlgorithm
from .lookup import LookupTable
from .options import GAOptions, GAResult

__all__ = ["Encoding", "bits_for_resolution", "resolution_for_bits", "CostEvaluator",
           "EvaluationBatch", "GeneticAlgorithm", "LookupTable", "GAOptions", "GAResult"]
