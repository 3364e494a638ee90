<?xml version="1.0" encoding="utf-8"?>
<tags version="1" time_base="sensor_time_s">
  <tag label="Leaf_1" start="1372636802.366667" end="1372636808.500000" source="lasa:Leaf_1:4"/>
  <tag label="Khamesh" start="1372636813.300000" end="1372636816.233333" source="lasa:Khamesh:6"/>
  <tag label="JShape" start="1372636819.433333" end="1372636822.933333" source="lasa:JShape:7"/>
  <tag label="Worm" start="1372636826.400000" end="1372636832.133333" source="lasa:Worm:5"/>
  <tag label="Trapezoid" start="1372636835.566667" end="1372636839.166667" source="lasa:Trapezoid:7"/>
  <tag label="RShape" start="1372636842.266667" end="1372636846.500000" source="lasa:RShape:4"/>
  <tag label="Multi_Models_4" start="1372636850.133333" end="1372636855.000000" source="lasa:Multi_Models_4:4"/>
  <tag label="Zshape" start="1372636859.233333" end="1372636863.166667" source="lasa:Zshape:5"/>
  <tag label="PShape" start="1372636867.866667" end="1372636873.500000" source="lasa:PShape:7"/>
  <tag label="Spoon" start="1372636877.000000" end="1372636881.966667" source="lasa:Spoon:7"/>
</tags>
