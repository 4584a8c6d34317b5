"""The methods and their algorithms, as pure code: every module takes typed
streams and parameters and returns results, with no file I/O (README,
"Methods"). A method is a module `<name>_method.py` with `run()` and
`parse_params()`; the packages under it (`rbpf`, `hybrid`, `map_merging`,
`howard`, `ukf`, `posegraph`) hold the algorithms."""
