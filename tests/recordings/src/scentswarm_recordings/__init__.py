"""Checks of scentswarm's recordings: run.mcap read by the `mcap` package, and
the live Foxglove WebSocket bridge spoken to with a client of our own."""
