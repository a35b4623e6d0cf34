# Module reconstruct: see DESIGN.md section 2.
