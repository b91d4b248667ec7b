"""CLEVR-IEP style functional programs and the one symbolic executor used by generator, oracle and evaluator."""

from shopvrb2.programs.executor import ExecutionResult, GraphObject, Status, execute, graph_from_scene
from shopvrb2.programs.program import FUNCTIONS, ProgramNode, nodes_from_strings, nodes_to_strings

__all__ = [
    "FUNCTIONS", "ExecutionResult", "GraphObject", "ProgramNode", "Status", "execute", "graph_from_scene",
    "nodes_from_strings", "nodes_to_strings",
]
