"""Hermite-Simpson direct collocation of one hybrid step: the NLP, its derivatives and their disk cache."""
