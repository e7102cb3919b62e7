"""The searches for the internal force: the paper's basis search and the full search.

Modules, in the order of the computation: :mod:`~planner.search.problem` (the problem data
and the one parameter table of the NLP), :mod:`~planner.search.nlp` (the NLP of the full
search and its KKT certificate), :mod:`~planner.search.lines` (closed-form margins along
lines), :mod:`~planner.search.basis` (the paper's basis search), the full search as a
pipeline — :mod:`~planner.search.starts` (feasible starts), :mod:`~planner.search.local`
(local solves) through :mod:`~planner.search.solvers` (the backends) with
:mod:`~planner.search.tangency` (the hooks of spatial contacts),
:mod:`~planner.search.candidates` (the candidate set and the choice),
:mod:`~planner.search.full` (the stages) — then :mod:`~planner.search.result` (typed,
verified results), :mod:`~planner.search.sensitivity` (pose gradients of the optimum) and
:mod:`~planner.search.gradcheck` (their finite-difference checks).
"""

from planner.search.basis import basis_results, basis_search, evaluate
from planner.search.full import full_results, full_search
from planner.search.problem import ProblemData
from planner.search.result import Certificate, SolveResult, Status

__all__ = ["Certificate", "ProblemData", "SolveResult", "Status", "basis_results",
           "basis_search", "evaluate", "full_results", "full_search"]
