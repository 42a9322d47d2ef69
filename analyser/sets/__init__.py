"""The 2^n-trees and the paper's sets: W, Q, aspects, characteristic surfaces, regions, domains, checks."""
