load am_declash.pdb, m
hide everything
set cartoon_transparency, 0
show sticks, resn POP
set stick_radius, 0.18
color grey70, resn POP and elem C
color tv_red, resn POP and elem O
color orange, resn POP and elem P
color skyblue, resn POP and elem N
color white, resn POP and elem H
hide sticks, resn POP and elem H
show cartoon, polymer.protein
color magenta, polymer.protein
show spheres, resn HOH and elem O
set sphere_scale, 0.35
color lightblue, resn HOH
set sphere_transparency, 0.55
show spheres, resn SOD+CLA
set sphere_scale, 0.9, resn SOD+CLA
color yellow, resn SOD
color green, resn CLA
bg_color white
set orthoscopic, 1
turn x, -90
orient m
turn x, -90
zoom m, -20
set ray_opaque_background, 1
set antialias, 1
ray 1400, 800
png /work/main/docs/bilayer.png
