<?xml version='1.0' encoding='UTF-8'?>
<!DOCTYPE learned_data SYSTEM "learned_data.dtd">
<learned_data format="1">
  <motion_class name="walk" cyclic="true">
    <motion_object name="walk" length="15" path="walk-e52466d5b5.motion"/>
  </motion_class>
  <motion_class name="run" cyclic="true">
    <motion_object name="run" length="10" path="run-812703c12e.motion"/>
  </motion_class>
  <motion_class name="jump" cyclic="false">
    <motion_object name="jump" length="17" path="jump-d8a318807c.motion"/>
  </motion_class>
</learned_data>
