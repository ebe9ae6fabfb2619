<?xml version='1.0' encoding='UTF-8'?>
<!DOCTYPE learned_data SYSTEM "learned_data.dtd">
<learned_data format="1">
  <motion_class name="walk" cyclic="true">
    <motion_object name="walk" length="17" path="walk-b14045f895.motion"/>
  </motion_class>
  <motion_class name="run" cyclic="true">
    <motion_object name="run" length="12" path="run-213730ff27.motion"/>
  </motion_class>
  <motion_class name="jump" cyclic="false">
    <motion_object name="jump" length="22" path="jump-a212f55141.motion"/>
  </motion_class>
</learned_data>
