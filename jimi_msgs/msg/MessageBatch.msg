# Messages published inside one process through its intra-process bus
# (jimi_common/intra_process.py), serialized (CDR) and sent in batches of ~10 ms, so that a
# recorder takes ~100 DDS messages a second instead of ~12 000 single ones. `jimi bag record`
# writes each message under its own topic and type, with its publish time as the log time.
# Published on <container>/telemetry only while somebody subscribes to it.

std_msgs/Header header      # stamp: when the batch was sent (node clock)
uint32 sequence             # batch counter from 0 (a gap = batches lost between the processes)
uint32 dropped              # messages not batched since the previous batch (buffer full)

string[] topics             # every topic the process publishes through its bus (resolved names)
string[] types              # their types, e.g. 'jimi_msgs/msg/ActuatorState' (same order)

uint16[] topic_index        # per message: its topic, an index into `topics`
int64[] stamps              # per message: publish time [ns] on the publisher's node clock
uint32[] ends               # per message: end offset of its CDR bytes in `data` [bytes]
uint8[] data                # the serialized messages, concatenated
