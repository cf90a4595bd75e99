# PyMOL script of docs/bilayer_mixed.png (Debian pymol; in the folder of mixed.pdb: /usr/bin/python3 -m pymol -cq bilayer_mixed_render.pml):
#   declash bilayer --size 126x132 --upper POPC:0.5,POPE:0.25,DOPC:0.25 --lower POPE --water 20 -o mixed.pdb
# Species by colour (the PDB names POPC and POPE both POP, from their patches): POPC grey (its
# choline's C13), POPE blue (its amine's HN1), DOPC orange (DOP); a slab 30 Å thick, seen side on.
load mixed.pdb, m
hide everything
select pe, byres (resn POP and name HN1)
select pc, byres (resn POP and name C13) and not pe
select dopc, resn DOP
select slab, byres (m and y > 50 and y < 80)
show sticks, (pc or pe or dopc) and slab and not elem H
set stick_radius, 0.22
color grey60, pc
color skyblue, pe
color orange, dopc
color red, (pc or pe or dopc) and elem P
show spheres, resn HOH and elem O and slab
set sphere_scale, 0.3
color lightblue, resn HOH
set sphere_transparency, 0.6
show spheres, resn SOD+CLA and slab
set sphere_scale, 0.9, resn SOD+CLA
color yellow, resn SOD
color green, resn CLA
bg_color white
set orthoscopic, 1
set_view (1,0,0, 0,0,-1, 0,1,0, 0,0,-330, 63,66,0, 280,380,0)
set ray_opaque_background, 1
set antialias, 1
ray 1100, 700
png bilayer_mixed.png
