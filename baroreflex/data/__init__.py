"""Data: the recording contract, synthetic scenarios, device and PhysioNet readers, beat
extraction, protocol events, and the atomic file writes everything else builds on."""
