"""JIMI's hardware contract: board protocol, codecs, boards file, board safety, Vicon stream."""
