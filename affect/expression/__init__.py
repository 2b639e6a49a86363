"""Expression learning: the 16-parameter wavelet code, its rewards and the DDPG agent."""
