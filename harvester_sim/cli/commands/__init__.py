"""Sub-commands of harvester-sim, one module per topic (discovered by cli.main)."""
