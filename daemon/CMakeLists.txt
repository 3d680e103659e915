# axybd — built once daemon sources exist.
