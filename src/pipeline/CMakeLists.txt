# Above the harness and learning: what joins them - the list of built-in controllers (control/,
# planning/ and learning/'s controllers under their names) and the table's training step with what a
# --profile means for a table run; the observation kinds beyond the learners' (observation_kinds.h) and
# `offroad dataset`'s recorder (dataset.h, npz_writer.h), and `offroad scaling` (scaling.h: it reads the
# checkpoints' metadata, nn/).
offroad_area(pipeline DEPENDS core sim episode control planning nn learning harness)
