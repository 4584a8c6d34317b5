"""The records every stage reads and writes, below the stages: the errors
they raise (`errors`), outputs that appear whole (`atomic`), the run record
(`run_record`), and the MCAP container with the project's message types
(`mcap_types`, `mcap_writer`, `mcap_reader`, `viewer_topics`) and the files
of a run's estimate (`estimates`) and of an evaluation's alignment
(`alignment`). It imports only `core` (docs/architecture.md)."""
