# Wire formats (scanrig/v1/*.proto) and their generated library: see issue 7.
