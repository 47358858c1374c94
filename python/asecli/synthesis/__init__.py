"""Controller synthesis: weights, generalised plants, H∞/H2 (SLICOT in a worker), D-K μ
synthesis and the case design pipeline."""
