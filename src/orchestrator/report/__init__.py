"""What a person reads after a run or a sweep: the terminal summary, report.md, the figures."""
