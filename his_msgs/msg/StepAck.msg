# Lock-step acknowledgement: a participant node publishes one StepAck after it has fully
# processed (and published its outputs for) the plant sample `sample_index`.
# The plant in lock-step mode advances only once every configured participant has acked.

std_msgs/Header header        # stamp: the acknowledged sample's stamp
string node_name              # fully qualified name of the acknowledging node
uint64 sample_index           # the acknowledged plant sample
