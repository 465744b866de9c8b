<!-- expect line 5 "Script port 'code': column 4: expected an expression": a Script that does not parse -->
<root BTCPP_format="4">
  <BehaviorTree ID="T">
    <Sequence>
      <Script code="leg:'FR'"/>
      <NonProbeStep leg="{leg}"/>
    </Sequence>
  </BehaviorTree>
</root>
