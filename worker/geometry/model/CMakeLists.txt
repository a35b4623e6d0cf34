# Module model: see DESIGN.md section 2.
