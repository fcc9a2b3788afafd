"""The runtime: config, the pipeline one recording goes through (calibrate, segments,
estimate, bands), batches, output ownership, ingest and plotting."""
