# No overrides: the default of the launch files' overrides:= argument (a parameter file
# must be given to every node; this one sets nothing).
/**:
  ros__parameters: {}
