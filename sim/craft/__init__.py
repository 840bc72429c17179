"""CRAFT (Ates et al., 2022): its 2D scenes replayed in our own code, and the environment built on them."""
