"""What watches a run block by block without steering it: metrics, the speed-trace check,
progress."""
