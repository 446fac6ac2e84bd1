# Above the harness and learning: what joins them - the list of built-in controllers (control/,
# planning/ and learning/'s controllers under their names) and the table's training step with what a
# --profile means for a table run.
offroad_area(pipeline DEPENDS core control planning learning harness)
