# Module animate: see DESIGN.md section 2.
