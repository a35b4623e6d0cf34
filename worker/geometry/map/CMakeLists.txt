# Module map: see DESIGN.md section 2.
