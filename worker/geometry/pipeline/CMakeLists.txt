# Module pipeline: see DESIGN.md section 2.
