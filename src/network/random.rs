//! Random (Mikado) networks (MODEL.md, "Random networks"). Written in the next step.
