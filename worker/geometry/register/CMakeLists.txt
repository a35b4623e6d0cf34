# Module register: see DESIGN.md section 2.
