"""The execution layer (thesis §3.5, §7.2): a plan's actions run in closed loop on MuJoCo
(:mod:`~core.execution.executor`), the task loop that observes, follows the automaton and replans
(:mod:`~core.execution.taskloop`), and the trace of a run (:mod:`~core.execution.trace`). It joins
planning, control and simulation, which know nothing of each other.
"""
