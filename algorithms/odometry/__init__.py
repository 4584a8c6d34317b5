"""Dead reckoning, the floor every method should beat: the adapter
`method.py` (method `odometry`) is all there is."""
