"""Pure warner core: observations and time in, warning out. No I/O here."""
