"""Neural-network building blocks shared by every agent: MobileNet-V2, the frame encoder, the
input normaliser, command branching and a cost counter."""
