"""UDP motor-board driver and Vicon pose bridge for JIMI."""
