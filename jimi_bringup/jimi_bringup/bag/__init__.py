"""rosbag2 (MCAP) recording, inspection and playback for JIMI, built on Ternaris rosbags."""
