"""Lightweight simulator of JIMI with motor-board and Vicon emulators."""
