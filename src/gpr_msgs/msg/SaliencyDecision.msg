# HVS-Net's gate decision for one B-scan pair.
# header.stamp: the pair's stamp (BScanPair.header.stamp); header.frame_id: as the pair.
std_msgs/Header header

# BScanPair.pair_index of the pair this decision is about.
uint64 pair_index

# True when the pair carries enough subsurface structure for a reliable displacement estimate.
bool salient

# Classifier score in [0, 1] (probability of "salient") and the threshold it was compared with.
float32 score
float32 threshold

# Identifier of the model that decided (weights file sha256 prefix and variant, e.g. "hvs:1a2b3c4d").
string model_id
