<?xml version='1.0' encoding='UTF-8'?>
<!DOCTYPE learned_data SYSTEM "learned_data.dtd">
<learned_data format="1">
  <motion_class name="walk" cyclic="true">
    <motion_object name="walk" length="17" path="walk-01f1ce9b41.motion"/>
  </motion_class>
  <motion_class name="run" cyclic="true">
    <motion_object name="run" length="12" path="run-470c554d4a.motion"/>
  </motion_class>
  <motion_class name="jump" cyclic="false">
    <motion_object name="jump" length="22" path="jump-7e8c88ab17.motion"/>
  </motion_class>
</learned_data>
