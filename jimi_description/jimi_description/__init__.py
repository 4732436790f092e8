"""Robot description of JIMI: parameters, Pinocchio model builder, HypoSEA spring law, frames."""
