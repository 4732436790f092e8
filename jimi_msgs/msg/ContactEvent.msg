# A hybrid event of the JIMI simulator (jimi_sim), located in time by root finding.
# Published on simulator/ground_truth/contact_events (reliable).

std_msgs/Header header      # stamp: sim time of the event; frame_id 'world'

uint8 TOUCHDOWN = 1
uint8 LIFTOFF = 2
uint8 FRICTION_VIOLATION = 3   # stance force or impact impulse outside the friction cone (3.4.7)
uint8 SLIP_START = 4
uint8 SLIP_STOP = 5
uint8 WALL_COLLISION = 6       # the foot ran into the side of a terrain box
uint8 PUSH = 7
uint8 BUS_OVERVOLTAGE = 8      # regeneration raised the bus above the board limit (4.6.4)
uint8 ZENO = 11                # event storm in one step (grazing, stick-slip chatter): ran on
uint8 FALL = 12                # knee, hip or head below the terrain (only the foot has contact)
uint8 kind
string kind_name            # 'TOUCHDOWN', ...

float64 foot_x              # [m], world
float64 foot_z              # [m], world
float64 impulse_x           # impact impulse on the foot [N s] (touch-down) or force [N] (friction)
float64 impulse_z           # [N s] / [N]
float64 energy_loss         # kinetic energy lost in the impact [J]
float64 friction_ratio      # |F_x| / (mu F_z); > 1 = outside the cone [-]
string detail
