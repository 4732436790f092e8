"""ROS plumbing every JIMI node package shares: executor, composition, I/O loop, clock, CDR."""
