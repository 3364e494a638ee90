<?xml version="1.0" encoding="utf-8"?>
<tags version="1" time_base="sensor_time_s">
  <tag label="Khamesh" start="1372636802.279667" end="1372636805.213000" source="lasa:Khamesh:6;action=0;actor=writer;body=5"/>
  <tag label="BendedLine" start="1372636808.346334" end="1372636813.813000" source="lasa:BendedLine:7;action=1;actor=writer;body=5"/>
  <tag label="Multi_Models_2" start="1372636817.879667" end="1372636821.046334" source="lasa:Multi_Models_2:5;action=2;actor=writer;body=5"/>
  <tag label="Multi_Models_3" start="1372636824.913000" end="1372636830.013000" source="lasa:Multi_Models_3:6;action=3;actor=writer;body=5"/>
  <tag label="Multi_Models_1" start="1372636833.113000" end="1372636835.646333" source="lasa:Multi_Models_1:4;action=4;actor=writer;body=5"/>
  <tag label="heee" start="1372636838.846334" end="1372636844.813000" source="lasa:heee:7;action=5;actor=writer;body=5"/>
  <tag label="WShape" start="1372636849.113000" end="1372636854.046334" source="lasa:WShape:7;action=6;actor=writer;body=5"/>
  <tag label="Sine" start="1372636858.546334" end="1372636864.546334" source="lasa:Sine:5;action=7;actor=writer;body=5"/>
  <tag label="LShape" start="1372636869.213000" end="1372636873.046334" source="lasa:LShape:4;action=8;actor=writer;body=5"/>
  <tag label="JShape_2" start="1372636876.913000" end="1372636880.646333" source="lasa:JShape_2:5;action=9;actor=writer;body=5"/>
</tags>
