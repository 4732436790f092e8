# Desired joint torques from the centroidal controller to the HypoSEA torque controllers.
std_msgs/Header header      # stamp: time the torques were computed
string[] name               # joint names, e.g. ['hip', 'knee']
float64[] torque            # desired joint torque [N m], same order as name; positive as the joint angle
