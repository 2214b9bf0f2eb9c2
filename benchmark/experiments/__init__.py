"""The experiments layer: the study runner, the studies and the comparison, their reports and the
command-line preamble. The runner is the only writer of results folders."""
