"""Launching, configuration, the jimi command-line tool, recording and plotting."""
