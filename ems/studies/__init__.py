"""Studies over many runs and what they write: ``compare`` (every strategy against the optimum) with its
figures and report, ``reproduce`` (the paper's study), ``sweep`` (component sizing) with its scenarios,
the figures of a single run (``plots``) and parallel execution (``parallel``)."""
