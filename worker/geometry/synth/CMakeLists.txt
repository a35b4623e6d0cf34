# Module synth: see DESIGN.md section 2.
