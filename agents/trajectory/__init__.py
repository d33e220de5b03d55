"""What every trajectory-generating agent shares: the output type, the command-branched model that
runs frame encoders once per distinct frame, the layer blocks and the losses."""
