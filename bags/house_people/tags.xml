<?xml version="1.0" encoding="utf-8"?>
<tags version="1" time_base="sensor_time_s">
  <tag label="Multi_Models_3" start="1372636805.233333" end="1372636810.333333" source="lasa:Multi_Models_3:6;action=0;actor=writer;body=2"/>
  <tag label="JShape_2" start="1372636810.833333" end="1372636814.566667" source="lasa:JShape_2:5;action=0;actor=second_writer;body=3"/>
  <tag label="Sine" start="1372636813.366667" end="1372636819.333333" source="lasa:Sine:6;action=1;actor=writer;body=2"/>
  <tag label="Sshape" start="1372636817.566667" end="1372636822.000000" source="lasa:Sshape:5;action=1;actor=second_writer;body=3"/>
  <tag label="_other:wave" start="1372636819.000000" end="1372636822.266667" source="everyday:wave:test;action=0;actor=passer_by;body=4"/>
  <tag label="Snake" start="1372636822.166667" end="1372636830.066667" source="lasa:Snake:6;action=2;actor=writer;body=2"/>
  <tag label="_other:point" start="1372636824.133333" end="1372636828.533333" source="everyday:point:test;action=1;actor=passer_by;body=4"/>
  <tag label="Saeghe" start="1372636825.633333" end="1372636830.100000" source="lasa:Saeghe:4;action=2;actor=second_writer;body=3"/>
  <tag label="_other:reach" start="1372636831.500000" end="1372636833.933333" source="everyday:reach:test;action=2;actor=passer_by;body=4"/>
  <tag label="JShape" start="1372636833.233333" end="1372636836.800000" source="lasa:JShape:4;action=3;actor=writer;body=2"/>
  <tag label="Multi_Models_2" start="1372636833.333333" end="1372636836.500000" source="lasa:Multi_Models_2:5;action=3;actor=second_writer;body=3"/>
  <tag label="Trapezoid" start="1372636840.500000" end="1372636844.100000" source="lasa:Trapezoid:7;action=4;actor=writer;body=2"/>
  <tag label="Multi_Models_4" start="1372636840.733333" end="1372636845.600000" source="lasa:Multi_Models_4:4;action=4;actor=second_writer;body=3"/>
  <tag label="_other:point" start="1372636846.633333" end="1372636850.233333" source="everyday:point:tune;action=5;actor=writer;body=2"/>
  <tag label="WShape" start="1372636849.733333" end="1372636853.966667" source="lasa:WShape:4;action=5;actor=second_writer;body=3"/>
  <tag label="BendedLine" start="1372636852.600000" end="1372636858.766667" source="lasa:BendedLine:4;action=6;actor=writer;body=2"/>
  <tag label="GShape" start="1372636857.466667" end="1372636864.200000" source="lasa:GShape:6;action=6;actor=second_writer;body=3"/>
  <tag label="_other:reach" start="1372636861.766667" end="1372636863.966667" source="everyday:reach:tune;action=7;actor=writer;body=2"/>
  <tag label="Line" start="1372636866.533333" end="1372636869.300000" source="lasa:Line:5;action=8;actor=writer;body=2"/>
  <tag label="NShape" start="1372636867.700000" end="1372636872.700000" source="lasa:NShape:5;action=7;actor=second_writer;body=3"/>
  <tag label="DoubleBendedLine" start="1372636873.400000" end="1372636880.433333" source="lasa:DoubleBendedLine:5;action=9;actor=writer;body=2"/>
</tags>
