# Module io: see DESIGN.md section 2.
