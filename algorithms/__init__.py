"""The methods and their algorithms, as pure code: every module takes typed
streams and parameters and returns results, with no file I/O (docs/methods.md,
"Methods"). Each package is an engine (`rbpf`, `hybrid`, `map_merging`,
`howard`, `ukf`, `posegraph`, `odometry`); a package that is a method
holds its adapter `method.py`, which declares it (`interface.py`,
`MethodDeclaration`), and `registry.py` lists the declarations."""
